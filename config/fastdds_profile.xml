<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for vtol_tracking runs (Fast DDS 2.x, the Jazzy default middleware).

  One change from Fast DDS's defaults: reliable writers send a heartbeat every 100 ms instead
  of every 3 s. A sample lost on the way (a busy reader's full shared-memory port, typically
  the recorder sharing the cores with the nodes) is resent only after the next heartbeat
  brings the reader's NACK, and it holds back every later sample of that topic until then.
  With 3 s heartbeats a 500 Hz stream stalls for seconds, and loses samples that left the
  writer's history meanwhile. QoS (reliability, depth, durability) still comes from the nodes.

  `vtol-tracking sim` and launch/sim.launch.py use this file when FASTRTPS_DEFAULT_PROFILES_FILE
  is not set; set that variable to your own profile to replace it.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="vtol_tracking_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
