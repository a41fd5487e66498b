<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for flexarm nodes on two hosts (docs/ros.md, "Planner and controller on
  one host, the sim on another"); loaded through FASTRTPS_DEFAULT_PROFILES_FILE.

  UDPv4 only: Fast DDS's built-in shared-memory transport is left out, so that two
  processes that happen to share a kernel (two network namespaces of one machine, as in
  test/netns) still talk over the network as two hosts do. Discovery goes to the peers of
  ROS_STATIC_PEERS (with ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: no multicast), with the same
  20 initial announcements every 100 ms as config/fastdds_localhost.xml.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>flexarm_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="flexarm_udp_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>flexarm_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period>
              <sec>0</sec>
              <nanosec>100000000</nanosec>
            </period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
