<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile of the runs spread over several hosts (docs/hosts.md): a reliable
     writer announces what it sent every 50 ms instead of every 3 s, so a packet lost on
     the network is asked for again within about 50 ms, not up to 3 s later (lockstep
     waits for every tick's messages).  Only the default writer and reader times; the
     discovery settings stay ROS 2's (ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_STATIC_PEERS). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_writer profile_name="ei_hosts_writer" is_default_profile="true">
      <times>
        <initial_heartbeat_delay><sec>0</sec><nanosec>5000000</nanosec></initial_heartbeat_delay>
        <heartbeat_period><sec>0</sec><nanosec>50000000</nanosec></heartbeat_period>
        <nack_response_delay><sec>0</sec><nanosec>0</nanosec></nack_response_delay>
      </times>
    </data_writer>
    <data_reader profile_name="ei_hosts_reader" is_default_profile="true">
      <times>
        <initial_acknack_delay><sec>0</sec><nanosec>5000000</nanosec></initial_acknack_delay>
        <heartbeat_response_delay><sec>0</sec><nanosec>0</nanosec></heartbeat_response_delay>
      </times>
    </data_reader>
  </profiles>
</dds>
