<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for vtol_tracking runs (Fast DDS 2.x, the Jazzy default middleware).

  Two changes from Fast DDS's defaults.

  1. Participants announce themselves every 250 ms instead of every 3 s. A process that starts
     while others are starting too can miss the 5 initial announcements (100 ms apart); it was
     then seen only at the next periodic one, up to 3 s later (a third process joining a
     recorder and a test: 5 of 8 starts here took 2.6-2.9 s to be seen, none with this file).
     The cost is a datagram of a few hundred bytes per participant and peer every 250 ms.

  2. Reliable writers send a heartbeat every 100 ms instead of every 3 s. A sample lost on the way (a busy reader's full shared-memory port, typically
  the recorder sharing the cores with the nodes) is resent only after the next heartbeat
  brings the reader's NACK, and it holds back every later sample of that topic until then.
  With 3 s heartbeats a 500 Hz stream stalls for seconds, and loses samples that left the
  writer's history meanwhile. QoS (reliability, depth, durability) still comes from the nodes.

  `vtol-tracking sim` and launch/sim.launch.py use this file when FASTRTPS_DEFAULT_PROFILES_FILE
  is not set; set that variable to your own profile to replace it.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="vtol_tracking_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="vtol_tracking_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
