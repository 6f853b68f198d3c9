<?xml version="1.0" encoding="UTF-8"?>
<!-- ptsmc: DDS on this machine only. Shared memory, plus UDPv4 on 127.0.0.1 for discovery (and for
     processes that cannot share memory); no builtin transports. Used with
     ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (see ptsmc_ros/runtime/isolation.py). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>loopback_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>loopback_udpv4</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="loopback_only_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>loopback_shm</transport_id>
          <transport_id>loopback_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
