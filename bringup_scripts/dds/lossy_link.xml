<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS default profiles for links that lose packets (docs/ros.md, "Lossy links";
  docs/reliability.md, item 9). Used by run_mission.sh lossy-link mode (it sets
  FASTRTPS_DEFAULT_PROFILES_FILE to this file); for nodes started by hand on several hosts,
  export FASTRTPS_DEFAULT_PROFILES_FILE=<repo>/bringup_scripts/dds/lossy_link.xml and
  GLIDER_LIVELINESS_LEASE_S=10 for every node.

  Why: a reliable writer repairs a lost datagram only after the reader's NACK, which answers a
  heartbeat; Fast DDS's default heartbeat period is 3 s, so every lost datagram of a lockstep hop
  cost up to 3 s (measured at 30 % loss: 5.3 s a step, liveliness flapping). A 50 ms heartbeat and
  prompt NACK/repair responses bring a lost datagram back within about 0.1 s (30 % loss: 0.8 s a
  step, nothing declared dead). Fast DDS sends periodic heartbeats only while samples are
  unacknowledged, so an idle or loss-free link carries little extra traffic. ROS QoS (history,
  reliability, durability, liveliness) still comes from the nodes: these profiles only set timing.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="glider_lossy_link_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      <nackResponseDelay><sec>0</sec><nanosec>5000000</nanosec></nackResponseDelay>
    </times>
  </data_writer>
  <data_reader profile_name="glider_lossy_link_reader" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>5000000</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
