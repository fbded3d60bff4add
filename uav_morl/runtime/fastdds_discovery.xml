<?xml version="1.0" encoding="UTF-8"?>
<!-- The participant of an rclpy node of uav_morl (uav_morl/runtime/discovery.py): it re-announces itself every
     0.5 s instead of Fast DDS's 3 s, so that a participant joining late finds it within a second. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="uav_morl" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
