// crdbrd_bench_station_load: the station under load, for docs/benchmarks.md. It prints, it
// asserts nothing.
//   crdbrd_bench_station_load [--clients N] [--seconds S] [--submit-every K] [--workers W]
// Defaults: 50 clients for 20 s, one request in 10 a submission of elephant.off (grid 2, 0.2 s
// of nesting), the others polling the job list, a job's status or the machines; one planning
// worker. `crdbrd station` runs as a child process on a free loopback port.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "load_driver.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  int clients = 50, every = 10, workers = 1;
  double seconds = 20;
  for (int i = 1; i < argc; ++i) {
    auto next = [&] { return i + 1 < argc ? argv[++i] : "0"; };
    if (!std::strcmp(argv[i], "--clients")) clients = std::atoi(next());
    else if (!std::strcmp(argv[i], "--seconds")) seconds = std::atof(next());
    else if (!std::strcmp(argv[i], "--submit-every")) every = std::max(1, std::atoi(next()));
    else if (!std::strcmp(argv[i], "--workers")) workers = std::max(1, std::atoi(next()));
    else {
      std::fprintf(stderr, "usage: crdbrd_bench_station_load [--clients N] [--seconds S] [--submit-every K] [--workers W]\n");
      return 2;
    }
  }
  std::ifstream in(std::string(CRDBRD_TEST_DATA) + "/elephant.off", std::ios::binary);
  std::stringstream mesh;
  mesh << in.rdbuf();
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_station_load_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  crdbrd::station_load::StationProcess station(CRDBRD_BIN, dir, workers, 100, "sim:grbl",
                                               {{"limits", {{"queued_jobs", 1000000}}}});
  if (station.url().empty()) {
    std::fprintf(stderr, "the station did not start:\n%s\n", station.log().c_str());
    return 1;
  }
  std::printf("station %s, %u cores\n", station.url().c_str(), std::thread::hardware_concurrency());
  const auto rep = crdbrd::station_load::run_load(station.port(), clients, seconds, mesh.str(),
                                                  "name=elephant.off&grid=2&sheet=600x400&nest-time=0.2", every);
  std::fputs(rep.table().c_str(), stdout);
  std::size_t missing = 0;
  for (long id : rep.submitted) missing += !rep.listed.count(id);
  std::printf("  every submitted job listed: %s (%zu missing)\n", missing ? "no" : "yes", missing);
  const int code = station.stop();
  std::printf("  station stopped with exit code %d\n", code);
  fs::remove_all(dir);
  return 0;
}
