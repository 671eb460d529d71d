<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of every movingmass_ros process (movingmass_ros/dds.py points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless a profile is set already). Only discovery timing differs
  from Fast DDS's defaults:

  - leaseAnnouncement 0.25 s (default 3 s): a node that starts late or is restarted (a killed
    controller or shaker driver) is often discovered only at the others' next periodic announcement.
    Measured here with six running participants and one newcomer on loopback: with the default, the
    last match took 2.2-2.6 s in 7 of 10 starts; with 0.25 s, at most 1.04 s in 10 starts.
  - initialAnnouncements 10 every 50 ms (default 5 every 100 ms): the same first second, denser.
  - leaseDuration 10 s (default 20 s): a killed process's endpoints are dropped after 10 s of
    silence, 40 announcement periods.

  And one transport setting: every endpoint receives on UDPv4 loopback (defaultUnicastLocatorList
  127.0.0.1), never through Fast DDS's shared-memory transport. With ROS_AUTOMATIC_DISCOVERY_RANGE=
  LOCALHOST, rmw_fastrtps (Jazzy) replaces the profile's transports with UDPv4-on-loopback plus shared
  memory, but leaves the endpoints' locators to the profile. Why: a reader process killed with SIGKILL
  while it held its shared-memory port's mutex left every writer to it blocked for good in
  SharedMemManager::Port::try_push (seen 5 times in about 115 killed recorders: the plant stopped).
  A UDP socket of a dead process cannot block its writers.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="movingmass_ros" is_default_profile="true">
      <rtps>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
            <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>50000000</nanosec></period></initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
