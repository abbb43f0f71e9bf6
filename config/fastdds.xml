<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS (rmw_fastrtps_cpp) settings of every fuzzypi process: scripts/env.sh points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless the user chose a file of their own. The ROS QoS of
  each topic (reliability, durability, depth) still comes from the node that makes it; this
  file only sets what ROS has no QoS for.

  heartbeatPeriod: how often a reliable writer asks its readers which samples they hold
  (Fast DDS's default is 3 s). sim_node waits at its end until every subscriber, the recorder
  above all, acknowledged its last states (nothing recorded is lost on a clean stop); a reader
  acknowledges when asked, so with 3 s every run's end waited up to 3 s for the next question
  (measured: 3.3-3.5 s from the sim's "finished" to the recorder's "bag closed" with the default,
  1.4-1.8 s with 50 ms). 50 ms costs one small message per writer and reader pair every 50 ms,
  on loopback.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="fuzzypi_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
