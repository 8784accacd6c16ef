add_library(foresight_common src/config.cpp src/log.cpp)
target_include_directories(foresight_common PUBLIC include)
target_link_libraries(foresight_common PUBLIC nlohmann_json::nlohmann_json)
