<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS transports for large same-machine messages (scene clouds of 1-5 MB).

  Load it in every process that PUBLISHES large clouds (scenario_node, a LiDAR
  driver, a bag player), before the process starts:
      export FASTDDS_DEFAULT_PROFILES_FILE=<share>/demos_ros/config/ros/fastdds_shm.xml
  The launch files, `make demo`/`make test`/`make bench`, tools/demo.py and the
  test suite set it for their processes.

  Why: with Fast DDS's stock transports a message that does not fit the
  built-in 512 KB shared-memory segment goes over UDP in 64 KB fragments, and
  a best-effort subscriber loses most messages above ~1 MB (bench/transport.py:
  1.6 MB and 4.8 MB clouds at 10 Hz, 0 of 30 delivered). With this profile on
  the publisher the whole message travels through one shared-memory buffer:
  30 of 30 delivered at every size. The subscriber needs no profile (its stock
  transports include shared memory); the profile on the subscriber alone does
  not help.

  segment_size: the publishing participant's shared-memory pool (bytes), which
  holds every message until all local subscribers have taken it; 64 MB is
  about 13 clouds of 4.8 MB in flight (16 MB measured as good at 30 Hz; raise
  it for single clouds of more than a few MB). Every participant that loads
  this profile takes one segment of /dev/shm memory while it runs: Docker's
  default /dev/shm (64 MB in all) is too small: give the container more with
  Docker's shm-size option (e.g. 1g) or the host's IPC namespace.
  UDPv4 stays enabled so that participants on other machines, or without shared
  memory, still discover and reach this one (large messages to them are still
  fragmented over UDP).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>demos_ros_shm</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>demos_ros_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="demos_ros_large_messages" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>demos_ros_shm</transport_id>
          <transport_id>demos_ros_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
