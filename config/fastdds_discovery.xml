<?xml version="1.0" encoding="UTF-8" ?>
<!--
  robolab_ros: Fast DDS participant profile for fast discovery (README, "DDS set-up").

  robolab launch / run / bag point FASTRTPS_DEFAULT_PROFILES_FILE (the name Fast DDS 2.14, i.e.
  Jazzy, reads) and FASTDDS_DEFAULT_PROFILES_FILE (the Fast DDS 3 name) here unless the user
  set a profiles file of their own (robolab_ros/dds.py).

  Why the periodic announcement, and not only the initial ones: a new participant sends its
  first DATA(p) before it starts receiving (Fast DDS RTPSParticipantImpl::enable() enables the
  builtin protocols, then registers the receivers). The running participants answer that
  first DATA(p) at once, and only once (PDPListener replies to a participant it has not seen
  before); over UDP on one host the answer arrives within a millisecond, before the new
  participant listens, and is lost. The new participant then learns of the running ones only
  from their next periodic announcement: every 3 s by default, so a new subscriber waited
  0-3 s for its first message. Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (metatraffic over
  UDP unicast only, to the 127.0.0.1 initial peers rmw_fastrtps adds) the answer was lost
  nearly every time; under SUBNET often. Announcing every 100 ms bounds that wait at 0.1 s
  for both ranges; it costs about 1 % of a core per participant (measured, bench_discovery).

  More initial announcements (10 x 50 ms instead of 5 x 100 ms) cover the other case: a
  participant that starts at the same moment and was not yet receiving when the new one
  announced itself.

  With this profile robolab also sets FASTDDS_BUILTIN_TRANSPORTS=UDPv4?sockets_size=1048576
  (robolab_ros/dds.py, where the why is): under SUBNET no shared memory (its port health
  check can hold a new participant's sends for 333 ms) and larger socket buffers (the burst
  of endpoint data a new participant is sent overflowed the default ones). A process started
  outside robolab needs both variables exported.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="robolab_fast_discovery" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>10</count>
              <period>
                <sec>0</sec>
                <nanosec>50000000</nanosec>
              </period>
            </initialAnnouncements>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>100000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <!--
      Reliable writers send a heartbeat every 50 ms instead of every 3 s: a reader that
      matched after a sample was written (or lost one) is repaired, and acknowledges, within
      50 ms. The plant's start of sim time waits for every subscriber to acknowledge the state
      at t = 0 (sim_nodes/manipulator_plant.py); with the default 3 s that took up to 3 s.
    -->
    <data_writer profile_name="robolab_fast_heartbeat" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
