# crdbrd::station — the fabrication station: config, the job store (SQLite), the runner (planning
# workers, machine threads) and the HTTP API (Boost.Beast). SQLite appears only in src/store.cpp,
# Beast only in src/http.cpp; no public header includes either.
crdbrd_library(station src/config.cpp src/store.cpp src/station.cpp src/planning.cpp src/machines.cpp
                src/job_options.cpp src/job_upload.cpp src/token.cpp src/http.cpp src/page.cpp)
target_link_libraries(crdbrd_station
  PUBLIC crdbrd::device crdbrd::layout crdbrd::planner nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::SQLITE3 Boost::boost)
