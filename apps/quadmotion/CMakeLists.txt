add_executable(quadmotion_cli
  main.cpp
  info.cpp
  check.cpp
  db.cpp
  synth.cpp
  demo.cpp
  search.cpp
  cycles.cpp
  gait.cpp
  eval.cpp
  eval_recognition.cpp
  recognize.cpp
  demo_recognition.cpp
  demo_retrieval.cpp
  reconstruct.cpp
  eval_recognition2d.cpp
  eval_reconstruction.cpp
  demo_reconstruction.cpp
  calibrate.cpp
  track.cpp
  demo_video.cpp
  convert.cpp
  serve.cpp)
set_target_properties(quadmotion_cli PROPERTIES OUTPUT_NAME quadmotion RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
include(server/server.cmake)
target_link_libraries(quadmotion_cli PRIVATE quadmotion_server quadmotion::quadmotion CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
target_include_directories(quadmotion_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(quadmotion_cli PRIVATE ${QUADMOTION_WARNINGS})
# `make install` / `cmake --install`: the CLI into <prefix>/bin (cmake/install.cmake has the library).
install(TARGETS quadmotion_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cli)
