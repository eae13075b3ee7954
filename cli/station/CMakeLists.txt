# crdbrd::station — the fabrication station: config, the job store (SQLite), the runner (planning
# workers, machine threads) and the HTTP API (Boost.Beast). SQLite appears only in src/store.cpp,
# Beast only in src/http.cpp (the server) and src/http_client.cpp (http_request); no public
# header includes either.
crdbrd_library(station src/config.cpp src/store.cpp src/station.cpp src/planning.cpp src/machines.cpp
                src/job_options.cpp src/job_upload.cpp src/token.cpp src/http.cpp src/http_checks.cpp
                src/upload_check.cpp src/http_client.cpp)
# Each job is planned in a worker process of its own (`crdbrd station-worker`): its side in
# plan_worker.cpp, the station's in planning.cpp, the child and its pipes in worker_process.cpp.
target_sources(crdbrd_station PRIVATE src/plan_worker.cpp src/worker_process.cpp)
target_link_libraries(crdbrd_station
  PUBLIC crdbrd::device crdbrd::layout crdbrd::planner nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::SQLITE3 Boost::boost)

# The operator's page lives in real files (web/) and is embedded at build time: the binary serves
# it without reading anything from disk.
set(STATION_WEB_FILES ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/station.js
                      ${CMAKE_CURRENT_SOURCE_DIR}/web/station.css)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_files.cpp
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${CMAKE_CURRENT_SOURCE_DIR}/web -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_files.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  DEPENDS ${STATION_WEB_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  COMMENT "Embedding the station's page (cli/station/web/)"
  VERBATIM)
target_sources(crdbrd_station PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/web_files.cpp)
