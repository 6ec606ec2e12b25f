# The server module of `quadmotion serve` (a static library, so the tests, the load test and
# the fuzz target link exactly what the CLI runs) and the viewer bundle (web/, npm + esbuild).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

add_library(quadmotion_server STATIC
  ${CMAKE_CURRENT_LIST_DIR}/params.cpp
  ${CMAKE_CURRENT_LIST_DIR}/api.cpp
  ${CMAKE_CURRENT_LIST_DIR}/http_server.cpp)
target_include_directories(quadmotion_server PUBLIC ${CMAKE_CURRENT_LIST_DIR}/..)
target_link_libraries(quadmotion_server
  PUBLIC quadmotion::quadmotion
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt PkgConfig::CPPHTTPLIB Threads::Threads)
target_compile_options(quadmotion_server PRIVATE ${QUADMOTION_WARNINGS})

# The viewer: `npm ci` from web/package-lock.json (only when the lock changed), then esbuild
# bundles web/src into <build>/viewer/viewer.js; index.html and the CSS are copied beside it.
# `quadmotion serve` serves <build>/viewer by default. No network at run time.
option(QUADMOTION_BUILD_VIEWER "Bundle the browser viewer with npm and esbuild" ON)
if(QUADMOTION_BUILD_VIEWER)
  find_program(QUADMOTION_NPM npm REQUIRED)
  set(web ${CMAKE_SOURCE_DIR}/web)
  set(viewer_out ${CMAKE_BINARY_DIR}/viewer)
  set(npm_stamp ${CMAKE_BINARY_DIR}/web-npm-ci.stamp)
  add_custom_command(OUTPUT ${npm_stamp}
    COMMAND ${QUADMOTION_NPM} ci --no-audit --no-fund --loglevel=error
    COMMAND ${CMAKE_COMMAND} -E touch ${npm_stamp}
    DEPENDS ${web}/package.json ${web}/package-lock.json
    WORKING_DIRECTORY ${web}
    COMMENT "npm ci (web/package-lock.json)")
  set(viewer_sources ${web}/src/main.js ${web}/src/figure.js ${web}/src/timeline.js
                     ${web}/static/index.html ${web}/static/style.css)
  add_custom_command(OUTPUT ${viewer_out}/viewer.js
    COMMAND ${CMAKE_COMMAND} -E make_directory ${viewer_out}
    COMMAND ${web}/node_modules/.bin/esbuild ${web}/src/main.js --bundle --format=esm --target=es2020
            --minify --sourcemap --log-level=warning --outfile=${viewer_out}/viewer.js
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${web}/static ${viewer_out}
    DEPENDS ${npm_stamp} ${viewer_sources}
    WORKING_DIRECTORY ${web}
    COMMENT "esbuild: web/src -> viewer/viewer.js")
  add_custom_target(viewer ALL DEPENDS ${viewer_out}/viewer.js)
endif()
