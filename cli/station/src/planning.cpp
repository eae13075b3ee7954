// The station's planning workers: a queued job becomes a job folder with machine programs.
#include <iostream>
#include <sstream>

#include "crdbrd/device/job_program.hpp"
#include "crdbrd/device/profile.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/planner.hpp"
#include "job_options.hpp"
#include "job_upload.hpp"
#include "station_impl.hpp"

namespace crdbrd::station {

void Station::Impl::worker_loop() {
  while (!stopping) {
    std::uint64_t generation;
    {
      std::lock_guard lock(mutex);
      generation = work_generation;
    }
    std::optional<Job> j;
    try {
      j = store->claim_queued();
    } catch (const std::exception& e) {
      std::cerr << "crdbrd station: job store: " << e.what() << "\n";
    }
    if (!j) {
      std::unique_lock lock(mutex);
      work.wait_for(lock, std::chrono::seconds(2), [&] { return stopping || work_generation != generation; });
      continue;
    }
    publish_job(j);
    plan_job(*j);
  }
}

void Station::Impl::program_and_wait(const Job& j, const layout::Layout& lay, const std::string& what, const std::string& sheet) {
  const Machine* m = machine(j.machine);
  if (!m) throw Error(ExitCode::usage, "the station has no machine " + j.machine + " (any more)");
  const auto programs = device::write_job_programs(j.job_dir, device::find_profile(m->profile), {});
  std::ostringstream msg;
  msg << what << layout::summarize(lay).sheets << " sheet(s)" << sheet << " for " << m->config.name << " ("
      << m->profile << "): waiting for the operator's start";
  publish_job(store->update(
      j.id,
      [&](Job& k) {
        k.state = JobState::ready;
        k.sheet = 1;
        k.sheets = static_cast<int>(programs.size());
        k.progress = 0;
        k.message = msg.str();
      },
      "", {JobState::planning}));
}


void Station::Impl::prepare_job(const Job& j) {
  try {
    const JobUpload up = read_job_upload(j.mesh_path, j.name);
    const layout::Layout& lay = up.layout;
    const Design& design = up.design;
    layout::write_job(lay, design, j.job_dir);
    // The job's own layout.json, as it was sent (write_job wrote it from what Layout keeps).
    write_file_atomically((fs::path(j.job_dir) / "layout.json").string(), up.layout_json + "\n");
    program_and_wait(j, lay, "a finished job: " + std::to_string(design.pieces.size()) + " pieces on ", "");
  } catch (const std::exception& e) {
    const JobState to = stopping ? JobState::queued : JobState::failed;
    publish_job(store->set_state(j.id, to, replace_all(e.what(), j.mesh_path, j.name), {JobState::planning}));
  }
}

void Station::Impl::plan_job(const Job& j) {
  if (j.source_kind == "job") return prepare_job(j);
  const auto t0 = Clock::now();
  const double budget = config.limits.plan_seconds;
  bool timed_out = false;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  try {
    JobSettings s = settings_of(options_of(j.options_json));
    MeshReport report;
    const Mesh mesh = load_mesh(j.mesh_path, s.mesh, &report);
    auto last = Clock::now() - std::chrono::seconds(10);
    s.plan.progress = [&](const std::string& stage, double f) {
      if (elapsed() > budget) timed_out = true;
      if (Clock::now() - last > std::chrono::milliseconds(250)) {
        last = Clock::now();
        publish("progress", {{"job", j.id}, {"stage", stage}, {"fraction", f}});
      }
      return !stopping && !timed_out;
    };
    PlanResult r = plan(mesh, s.plan);
    r.design.source.mesh = j.name;
    r.design.source.triangles = mesh.triangles.size();
    r.design.source.transform = report.transform;
    if (stopping) throw Error(ExitCode::interrupted, "stopped");
    s.layout.time_limit_s = std::max(0.1, std::min(s.layout.time_limit_s, budget - elapsed()));
    publish("progress", {{"job", j.id}, {"stage", "layout"}, {"fraction", 0.0}});
    const layout::Layout lay = layout::make_layout(r.design, s.layout);
    layout::write_job(lay, r.design, j.job_dir);
    program_and_wait(j, lay, std::to_string(r.design.pieces.size()) + " pieces on ", " of " + s.layout.sheet.name);
  } catch (const std::exception& e) {
    std::string why = e.what();
    JobState to = JobState::failed;
    if (stopping) {
      to = JobState::queued;
      why = "the station stopped during planning: queued again";
    } else if (timed_out) {
      why = "planning took longer than the station's limit of " + std::to_string(static_cast<int>(budget)) +
            " s (limits.plan_seconds); try fewer planes or a smaller beam";
    } else if (dynamic_cast<const std::bad_alloc*>(&e)) {
      why = "out of memory; try fewer planes or a smaller mesh";
    }
    why = replace_all(why, j.mesh_path, j.name);
    publish_job(store->set_state(j.id, to, why, {JobState::planning}));
  }
}

}  // namespace crdbrd::station
