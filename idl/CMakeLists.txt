# DDS types generated from foresight.idl with Debian's fastddsgen at build time.
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(gen_sources ${gen_dir}/foresight.cxx ${gen_dir}/foresightPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${gen_sources} ${gen_dir}/foresight.h ${gen_dir}/foresightPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND ${FASTDDSGEN} -d ${gen_dir} -replace ${CMAKE_CURRENT_SOURCE_DIR}/foresight.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/foresight.idl
  COMMENT "fastddsgen foresight.idl")
add_library(foresight_idl ${gen_sources})
# generated code is not ours to fix: no warnings from it
set_source_files_properties(${gen_sources} PROPERTIES COMPILE_OPTIONS "-w")
target_include_directories(foresight_idl SYSTEM PUBLIC ${gen_dir})
target_link_libraries(foresight_idl PUBLIC fastrtps fastcdr)
