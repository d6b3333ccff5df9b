<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS defaults for this project's processes (env.sh sets FASTRTPS_DEFAULT_PROFILES_FILE to this file
     unless one is already set).
     leaseAnnouncement 0.25 s (Fast DDS: 3 s): participants re-announce themselves often, so a short-lived
     `ros2` command (there is no ros2 daemon here) discovers the graph in well under a second; the cost is a
     few small packets per second per process on the loopback interface.
     leaseDuration 1 s (Fast DDS: 20 s): how long the others keep a participant that stopped announcing.
     A node killed with SIGKILL and restarted gets the same participant id, hence the same shared-memory
     port, while the others still hold the dead participant and the port they opened for it; until its
     lease ran out, what they send to the new process could be lost and waited for a heartbeat (3 s) or
     longer. Restarting a node takes more than 1 s here, so the dead one is gone first (issue 16:
     12 kill -9 and restart cycles, a restarted publisher first seen 3.0 s after it was up in 2 of 12
     with a 10 s lease, 0.01-0.03 s in 12 of 12 with this profile). A live participant asserts its
     lease with every message it sends, and with the announcements four times per lease. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="bore_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>1</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
