<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS defaults for the swarm graph (launch_graph.py sets FASTRTPS_DEFAULT_PROFILES_FILE to
     this file unless the caller set it). The ROS QoS of every endpoint still applies
     (RMW_FASTRTPS_USE_QOS_FROM_XML is not set); only protocol timing changes:
     a reliable writer announces its samples every 100 ms instead of every 3 s, so a reader that
     missed one (a transport buffer overflowed while its process was starved of CPU) asks for it
     again within ~0.1 s rather than holding every later sample of that topic for seconds.
     A participant announces itself 40 times, every 50 ms, when it starts (Fast DDS: 5 times every
     100 ms, then every 3 s): a node that starts into a running graph (a respawned recorder or
     policy node) is discovered by the others and receives its first sample within ~0.5 s
     instead of ~2 s (docs/ros_graph.md, "Supervision"). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="swarm_graph_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>1</sec>
              <nanosec>0</nanosec>
            </leaseAnnouncement>
            <initialAnnouncements>
              <count>40</count>
              <period>
                <sec>0</sec>
                <nanosec>50000000</nanosec>
              </period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="swarm_graph_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
