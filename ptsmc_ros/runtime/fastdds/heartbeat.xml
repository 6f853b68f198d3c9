<?xml version="1.0" encoding="UTF-8" ?>
<!-- ptsmc demo, when the user chose the discovery range: every writer announces a heartbeat every
     50 ms instead of 3 s (see loopback_heartbeat.xml). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ptsmc_demo_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
