<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of the birotor graph (ros_ws/env.sh points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless you set it yourself).

  Two periods change. The participant announcement: 0.3 s instead of Fast DDS's 3 s. With
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (unicast discovery on 127.0.0.1), a participant that
  starts after others was matched only at their next periodic announcement: 3 to 4 s for six
  processes started 0.4 s apart, 0.5 to 0.7 s with this profile (measured on the project's
  2-core machine). The launcher waits for discovery twice before the simulation starts, so
  this cut a main-demo run from 9.9 s to 7.2 s of wall time. Transports, peers and the
  discovery range are untouched: the rmw still applies ROS_AUTOMATIC_DISCOVERY_RANGE.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="birotor_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>300000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!--
    Writers send their HEARTBEAT every 0.2 s instead of 3 s (the default publisher profile:
    ROS publishers are Fast DDS publishers, "Configuring Fast DDS in ROS 2" in its docs). A
    reliable sample lost on the way is repaired once the reader hears the next heartbeat;
    in lock-step everything waits for it, so one loss could stall the graph for up to 3 s.
    It costs about 5 small messages a second per writer on loopback.
  -->
  <publisher profile_name="birotor_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>200000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
