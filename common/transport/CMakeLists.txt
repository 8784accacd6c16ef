# Module common/transport (layer 1, transport; README.md): the DDS participant, topics, partitions,
# QoS and security. Only the processes at the transport edge link this.
add_library(foresight_dds src/dds.cpp)
target_include_directories(foresight_dds PUBLIC include)
target_link_libraries(foresight_dds PUBLIC foresight_common fastrtps fastcdr)
target_compile_definitions(foresight_dds PRIVATE FORESIGHT_DEFAULT_QOS="${CMAKE_SOURCE_DIR}/deploy/qos/foresight_qos.xml")
