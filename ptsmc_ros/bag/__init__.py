"""rosbag2 bags: the recorder (``recorder``), ``ptsmc bag record`` (``record``) and ``ptsmc bag info`` (``info``).

Bags are written and read with the ``rosbags`` package (MCAP by default, sqlite3 on request):
``ros2 bag``, PlotJuggler and Foxglove open them.
"""
