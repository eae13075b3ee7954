// The station's machine threads: a job's sheet is cut when the operator starts it.
#include <algorithm>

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
    cut(m, id, resume);
    lock.lock();
  }
}

void Station::Impl::finish(Machine& m, std::int64_t id, MachineState machine_state, const std::string& machine_message,
            const std::function<void(Job&)>& change) {
  const std::optional<Job> done = store->update(id, change, "", {JobState::cutting, JobState::paused});
  {
    std::lock_guard lock(mutex);
    m.status.job = 0;
    m.status.progress = 0;
    m.status.state = machine_state;
    m.status.message = machine_message;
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
  auto on_event = [&](const device::CutEvent& e) {
    if (e.kind == device::CutEvent::Kind::log) {
      try {
        store->add_event(id, e.text);
      } catch (...) {
      }
      publish("log", {{"job", id}, {"machine", m.config.name}, {"text", e.text}});
      return;
    }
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
    // Nothing moved: the job waits as it was.
    const auto* err = dynamic_cast<const Error*>(&e);
    const bool device_problem = err && err->code() == ExitCode::device_error;
    const std::string why = std::string("the cut could not start: ") + e.what();
    finish(m, id, device_problem ? MachineState::offline : MachineState::idle, why, [&](Job& k) {
      k.state = resume ? JobState::interrupted : JobState::ready;
      k.message = why;
    });
    return;
  }
  const std::string what = r.result.message;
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
