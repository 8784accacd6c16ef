<?xml version="1.0" encoding="UTF-8"?>
<!-- Foresight's QoS profiles (Fast DDS 2.9). Processes load this file at start (FORESIGHT_QOS
     overrides the path). Transports: shared memory with a 16 MiB segment for one host, UDPv4 with
     4 MiB socket buffers across hosts (DESIGN.md "DDS facts measured"). -->
<!-- Data-sharing is off: the types are unbounded, and data-sharing segments left by a killed
     process are not reclaimed by `fastdds shm clean`. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>foresight_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <maxMessageSize>4194304</maxMessageSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>foresight_udp</transport_id>
        <type>UDPv4</type>
        <!-- FORESIGHT_PEERS: announce to participant ids 0..31 of each peer host -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="foresight_participant" is_default_profile="true">
      <rtps>
        <!-- a killed process is forgotten after 3 s instead of the default 20 s -->
        <builtin>
          <discovery_config>
            <leaseDuration><sec>3</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>foresight_shm</transport_id>
          <transport_id>foresight_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>

    <!-- transitions and episodes: nothing may be lost. KEEP_ALL with a bounded history: a writer
         whose reader falls behind blocks (up to max_blocking_time) instead of overwriting. -->
    <data_writer profile_name="transitions_writer">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>5</sec></max_blocking_time></reliability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><allocated_samples>16</allocated_samples></resourceLimitsQos>
      </topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="transitions_reader">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
      </qos>
      <topic><historyQos><kind>KEEP_ALL</kind></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- tests only (foresight-inject --kind slow-reader): a reliable reader that never takes its
         samples and has room for 4; matched with a writer, it would hold that writer's history -->
    <data_reader profile_name="slow_reader">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
      </qos>
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
    </data_reader>

    <!-- the transport benchmark's LoanedBatch (bounded, plain): data-sharing and loaned samples on
         one host (tests/bench/bench_dds.cpp loaned-pub / loaned-sub); not used by the fleet -->
    <data_writer profile_name="loaned_writer">
      <qos>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>5</sec></max_blocking_time></reliability>
      </qos>
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="loaned_reader">
      <qos>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
      </qos>
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <!-- weights: late joiners get the latest version's chunks -->
    <data_writer profile_name="weights_writer">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="weights_reader">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- schedule and checkpoint announcements: the latest one for late joiners -->
    <data_writer profile_name="latest_writer">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="latest_reader">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
    </data_reader>

    <!-- checkpoints pulled over DDS (foresight-eval --from-fleet): requests and the chunks that
         answer them are VOLATILE, so a late joiner never gets an old reply; the chunks RELIABLE
         with a bounded KEEP_ALL writer history (16 chunks: with 1 MiB chunks a pull holds at most
         16 MiB beside the file), so a slow reader makes the learner's serving thread wait. -->
    <data_writer profile_name="checkpoint_request_writer">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="checkpoint_request_reader">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos></topic>
    </data_reader>
    <data_writer profile_name="checkpoint_data_writer">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>5</sec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
      </qos>
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>16</max_samples><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="checkpoint_data_reader">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_ALL</kind></historyQos></topic>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- status: 1 Hz, losing one is fine -->
    <data_writer profile_name="status_writer">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="status_reader">
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos></topic>
    </data_reader>
  </profiles>
</dds>
