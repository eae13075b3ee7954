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
# The design editor for a job (`crdbrd edit` in such a child, started through station-worker).
target_sources(crdbrd_station PRIVATE src/editors.cpp)
target_link_libraries(crdbrd_station
  PUBLIC crdbrd::device crdbrd::layout crdbrd::planner crdbrd::http nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::SQLITE3 Boost::boost)

# The operator's page lives in real files (web/) and is embedded at build time: the binary serves
# it without reading anything from disk.
set(STATION_WEB ${CMAKE_CURRENT_SOURCE_DIR}/web)
crdbrd_embed_web(TARGET crdbrd_station OUTPUT web_files.cpp HEADER web_files.hpp NAMESPACE crdbrd::station
                 VARIABLE kWebFiles COUNT kWebFileCount WHAT "the station's page (cli/station/web/)"
                 FILES ${STATION_WEB}/index.html / text/html
                       ${STATION_WEB}/station.js /station.js text/javascript
                       ${STATION_WEB}/station.css /station.css text/css)
