// The station's machine threads: a job's sheet is cut when the operator starts it.
#include <algorithm>
#include <iostream>
#include <thread>

#include "crdbrd/device/cut_job.hpp"
#include "crdbrd/device/job_program.hpp"
#include "crdbrd/device/profile.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/planner/error.hpp"
#include "station_impl.hpp"

namespace crdbrd::station {

bool Station::Impl::device_opens(const Machine& m, std::string& why) {
  try {
    const device::DeviceUri uri = device::parse_device_uri(m.config.device);
    if (uri.kind == device::DeviceUri::Kind::sim) return true;
    device::OpenOptions oo;
    oo.connect_timeout = std::chrono::milliseconds(2000);
    auto t = device::open_transport(uri, oo);
    t->close();
    return true;
  } catch (const std::exception& e) {
    why = e.what();
    return false;
  }
}

void Station::Impl::machine_loop(Machine& m) {
  std::unique_lock lock(mutex);
  for (bool first = true;; first = false) {
    // An offline machine is tried at once and then every few seconds; once its device opens it
    // is idle again.
    const bool offline = m.status.state == MachineState::offline;
    if (offline && !first) m.wake.wait_for(lock, kReconnectInterval, [&] { return stopping || m.pending != 0; });
    else if (!offline) m.wake.wait(lock, [&] { return stopping || m.pending != 0; });
    if (stopping && m.pending == 0) return;
    if (m.pending == 0) {
      if (m.status.state != MachineState::offline) continue;
      lock.unlock();
      std::string why;
      const bool back = device_opens(m, why);
      lock.lock();
      if (m.pending != 0 || m.status.state != MachineState::offline) continue;
      if (back) {
        m.status.state = MachineState::idle;
        m.status.message = "connected again";
      } else if (m.status.message == why) {
        continue;  // still away, nothing new to tell
      } else {
        m.status.message = why;
      }
      lock.unlock();
      publish_machine(m);
      lock.lock();
      continue;
    }
    const std::int64_t id = m.pending;
    const bool resume = m.resume;
    m.pending = 0;
    lock.unlock();
    try {
      cut(m, id, resume);
    } catch (const std::exception& e) {  // the thread goes on whatever failed (the store, memory)
      fail_cut(m, id, e.what());
    } catch (...) {
      fail_cut(m, id, "an unknown exception");
    }
    lock.lock();
  }
}

void Station::Impl::fail_cut(Machine& m, std::int64_t id, const std::string& what) {
  // cut() stops the machine on every path that streams; this is for a failure around it.
  m.control.abort = true;
  std::cerr << "crdbrd station: machine " << m.config.name << ", job " << id << ": " << what << "\n";
  finish(m, id, MachineState::idle, "the cut failed on this side: " + what, [&](Job& k) {
    k.state = JobState::interrupted;
    k.message = "the cut failed on the station's side (" + what + "): start resumes it";
  });
}

void Station::Impl::finish(Machine& m, std::int64_t id, MachineState machine_state, const std::string& machine_message,
            const std::function<void(Job&)>& change) {
  // The machine is free first, so whoever sees the job's outcome in the store sees it free too.
  {
    std::lock_guard lock(mutex);
    m.status.job = 0;
    m.status.progress = 0;
    m.status.state = machine_state;
    m.status.message = machine_message;
  }
  // The outcome goes to the store; when the store cannot be written (disk full), it is tried
  // again for a few seconds, then the job stays `cutting` in the store, which a restart turns
  // into `interrupted` (resumable).
  std::optional<Job> done;
  std::string store_problem;
  for (int attempt = 0; attempt < 6; ++attempt) {
    try {
      done = store->update(id, change, "", {JobState::cutting, JobState::paused});
      store_problem.clear();
      break;
    } catch (const std::exception& e) {
      store_problem = e.what();
      if (stopping) break;
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
  }
  if (!store_problem.empty()) {
    std::cerr << "crdbrd station: job " << id << ": the outcome of the cut could not be stored: " << store_problem << "\n";
    std::lock_guard lock(mutex);
    m.status.message = "the job store cannot be written (disk full?): restart the station, then resume job " +
                       std::to_string(id);
  }
  publish_job(done);
  publish_machine(m);
}

void Station::Impl::cut(Machine& m, std::int64_t id, bool resume) {
  const Job j = *store->job(id);
  device::CutOptions co;
  co.job_dir = j.job_dir;
  co.device_uri = m.config.device;
  co.sheet = j.sheet;
  co.profile = m.profile;
  co.resume = resume;
  co.sim_time_scale = m.config.sim_time_scale;
  const int sheets = std::max(1, j.sheets);
  auto last_publish = Clock::now() - std::chrono::seconds(10), last_store = last_publish;
  bool streamed = false;  // a progress report came: the machine has been sent the program
  auto on_event = [&](const device::CutEvent& e) {
    if (e.kind == device::CutEvent::Kind::log) {
      const std::string text = scrub_paths(e.text, j);
      try {
        store->add_event(id, text);
      } catch (...) {
      }
      publish("log", {{"job", id}, {"machine", m.config.name}, {"text", text}});
      return;
    }
    streamed = true;
    const device::Progress& p = e.progress;
    const double fraction = std::clamp((j.sheet - 1 + p.percent / 100) / sheets, 0.0, 1.0);
    {
      std::lock_guard lock(mutex);
      m.status.progress = fraction;
    }
    const auto now = Clock::now();
    if (now - last_store > std::chrono::seconds(1)) {
      last_store = now;
      try {
        store->set_progress(id, fraction);
      } catch (...) {
      }
    }
    if (now - last_publish > std::chrono::milliseconds(250)) {
      last_publish = now;
      publish("progress", {{"job", id},
                           {"machine", m.config.name},
                           {"sheet", j.sheet},
                           {"fraction", fraction},
                           {"percent", p.percent},
                           {"eta_s", p.eta_s},
                           {"operation", p.operation},
                           {"state", p.state},
                           {"x", p.position_mm.x},
                           {"y", p.position_mm.y},
                           // The program line executing (-1: not known now); in sheet-N.gcode/.hpgl
                           // as the job folder has it unless resumed (a shortened program).
                           {"line", p.executing_line},
                           {"resumed", resume}});
    }
  };
  device::CutReport r;
  try {
    if (!resume) device::write_job_programs(j.job_dir, device::find_profile(m.profile), {}, j.sheet);
    r = device::run_cut(co, m.control, on_event);
  } catch (const std::exception& e) {
    // run_cut throws only before anything moves: the job waits as it was. Should anything have
    // been streamed all the same, the job is resumable, never ready again (that would cut the
    // sheet from its start).
    const auto* err = dynamic_cast<const Error*>(&e);
    const bool device_problem = err && err->code() == ExitCode::device_error;
    const std::string why = std::string(streamed ? "the cut stopped: " : "the cut could not start: ") +
                            scrub_paths(e.what(), j);
    finish(m, id, device_problem ? MachineState::offline : MachineState::idle, why, [&](Job& k) {
      k.state = resume || streamed ? JobState::interrupted : JobState::ready;
      k.message = why + (resume || streamed ? "; start resumes it" : "");
    });
    return;
  }
  const std::string what = scrub_paths(r.result.message, j);
  const std::string sheet_text = "sheet " + std::to_string(j.sheet) + " of " + std::to_string(sheets);
  switch (r.result.outcome) {
    case device::StreamOutcome::done:
      finish(m, id, MachineState::idle, "", [&](Job& k) {
        if (k.sheet < sheets) {
          k.state = JobState::ready;
          k.progress = static_cast<double>(k.sheet) / sheets;
          k.message = sheet_text + " cut: load the next board, then start sheet " + std::to_string(k.sheet + 1);
          ++k.sheet;
        } else {
          k.state = JobState::done;
          k.progress = 1;
          k.message = "all " + std::to_string(sheets) + " sheet(s) cut";
        }
      });
      return;
    case device::StreamOutcome::aborted:
      if (stopping) {
        finish(m, id, MachineState::idle, "", [&](Job& k) {
          k.state = JobState::interrupted;
          k.message = "the station shut down during " + sheet_text +
                      " (held, then stopped with the beam off): start resumes it";
        });
      } else {
        finish(m, id, MachineState::idle, "", [&](Job& k) {
          k.state = JobState::aborted;
          k.message = "aborted by the operator during " + sheet_text + " (the machine stopped with the beam off)";
        });
      }
      return;
    case device::StreamOutcome::error:
    case device::StreamOutcome::alarm: {
      const bool alarm = r.result.outcome == device::StreamOutcome::alarm;
      finish(m, id, alarm ? MachineState::alarm : MachineState::idle, what, [&](Job& k) {
        k.state = JobState::failed;
        k.message = sheet_text + ": " + what;
      });
      return;
    }
    case device::StreamOutcome::lost:
    case device::StreamOutcome::timeout:
      finish(m, id, MachineState::offline, what, [&](Job& k) {
        k.state = JobState::interrupted;
        k.message = sheet_text + ": the machine went away (" + what + "): start resumes it";
      });
      return;
    case device::StreamOutcome::host_error:
      finish(m, id, MachineState::idle, what, [&](Job& k) {
        k.state = JobState::interrupted;
        k.message = sheet_text + ": " + what + ". Fix the station's side, then start resumes the cut at contour " +
                    std::to_string(r.resume_stroke + 1) + " of " + std::to_string(r.strokes_total);
      });
      return;
  }
}

void Station::Impl::hold(std::int64_t id, bool on) {
  Machine* m = nullptr;
  std::optional<Job> changed;
  {
    std::lock_guard lock(mutex);
    const Job j = self->job(id);
    const JobState from = on ? JobState::cutting : JobState::paused;
    m = machine_of(id);
    if (j.state != from || !m)
      throw RequestError(409, "job " + std::to_string(id) + " is " + job_state_name(j.state) + ", not " +
                                  job_state_name(from) +
                                  (j.state == JobState::interrupted ? " (an interrupted job resumes with start)" : ""));
    m->control.hold = on;
    changed = store->set_state(id, on ? JobState::paused : JobState::cutting, on ? "feed hold" : "", {from});
    m->status.state = on ? MachineState::paused : MachineState::cutting;
  }
  publish_job(changed);
  publish_machine(*m);
}

}  // namespace crdbrd::station
