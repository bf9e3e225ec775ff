add_executable(panoman panoman_cli.cpp model_commands.cpp curve_command.cpp fit_command.cpp)
target_link_libraries(panoman PRIVATE core CLI11::CLI11 nlohmann_json::nlohmann_json)
