<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of the birotor graph (ros_ws/env.sh points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless you set it yourself).

  Only the participant announcement period changes: 0.3 s instead of Fast DDS's 3 s. With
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
</profiles>
