# Synthesis of the built-in training data. Uses base .. model, not solve.
file(GLOB PANOMAN_DATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(panoman_data STATIC ${PANOMAN_DATA_SOURCES})
target_link_libraries(panoman_data PUBLIC panoman_model PRIVATE nlohmann_json::nlohmann_json)
