<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile for the graph split over network namespaces (ros_ws/scripts/netns_graph.py),
     i.e. for nodes on different hosts. Two things:
     1. UDPv4 only: Fast DDS's built-in shared-memory transport is switched off. Processes in
        different network namespaces of one machine share /dev/shm and could in principle
        exchange samples through it, bypassing the links that stand in for the network; on real
        hosts it changes nothing for traffic between hosts (shared memory only works within one).
     2. The same writer timing as fastdds_graph.xml: reliable writers send heartbeats every
        100 ms instead of every 3 s, so a sample a loaded reader missed is asked for again
        within about 0.1 s (docs/ros_graph.md, "Recording losses").
     The ROS QoS of every endpoint still applies (RMW_FASTRTPS_USE_QOS_FROM_XML is not set).
     Discovery is not set here: multicast by default, or a discovery server through the
     ROS_DISCOVERY_SERVER / ROS_SUPER_CLIENT environment variables (docs/deployment.md). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>swarm_udp4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="swarm_netns_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>swarm_udp4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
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
