<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS defaults for this project's processes (env.sh sets FASTRTPS_DEFAULT_PROFILES_FILE to this file
     unless one is already set).
     Participants re-announce themselves every 0.5 s instead of every 3 s, so a short-lived `ros2` command
     (there is no ros2 daemon here) discovers the graph in well under a second; the cost is a few small
     packets per second per process on the loopback interface.
     Reliable writers send their periodic heartbeat every 0.1 s instead of every 3 s. A writer and a
     reader match on each side at different moments; what the writer sends before the reader knows it
     (the data and the first heartbeat) is dropped, and the reader gets it only at the next periodic
     heartbeat. With 3 s, restarted nodes rejoined the lockstep 3, 6 or 9 s late (docs/DESIGN.md, faults).
     Fast DDS sends the periodic heartbeat only while a sample is unacknowledged. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="bore_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>10</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="bore_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
