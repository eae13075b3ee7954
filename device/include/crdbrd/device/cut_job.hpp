#pragma once
/// \file cut_job.hpp
/// Cutting one sheet of a job folder on a machine: the program rebuilt from the job's layout and
/// profile, the streamer of the machine's dialect, and the job's state and log kept in the job
/// folder so an interrupted cut — an abort, a lost link, an error, crdbrd itself killed — can be
/// resumed at the first contour that was not completely cut (at most that one is cut twice).
///
/// Files in the job folder: `sheet-N.gcode|.hpgl` (the program sent), `profile.json`,
/// `cut-state.json` (written atomically at every change of contour and at the end), `cut.log`
/// (appended), and for simulated devices the trace `sim-trace-N.json/.svg/.png`.
#include <functional>
#include <string>

#include "crdbrd/device/stream.hpp"

namespace crdbrd::device {

struct CutOptions {
  std::string job_dir;
  std::string device_uri;   ///< see transport.hpp; "sim:grbl" / "sim:hpgl" for a simulator
  int sheet = 1;            ///< 1-based
  std::string profile;      ///< name or file; empty: the job's profile.json, else the dialect's built-in
  bool resume = false;      ///< continue an interrupted cut of this sheet from its state
  bool dry_run = false;     ///< send to a simulator of the same machine instead of the device
  bool force = false;       ///< GRBL: run a laser job although $32=0
  bool send_response = false;  ///< GRBL: one line in flight instead of character counting
  double sim_time_scale = 1;   ///< simulated devices: motion this many times faster than real
  int sim_baud = 0;            ///< simulated devices: line speed (0: unlimited)
  bool frame_only = false;  ///< trace the job's bounding box with the beam off, cut nothing
};

/// What the operator sees while a cut runs.
struct CutEvent {
  enum class Kind { log, progress } kind = Kind::log;
  std::string text;   ///< log: a line for the operator and cut.log
  Progress progress;  ///< progress
};

struct CutReport {
  StreamResult result;
  int strokes_total = 0;
  int resume_stroke = 0;     ///< 0-based contour a resume starts at (== strokes_total: nothing left)
  bool resumed = false;      ///< this run was a resume
  std::string device;        ///< the transport's description
  std::string trace_stem;    ///< simulated devices: where the trace was written (without extension)
  /// false: the final cut-state.json could not be written (disk full, no descriptors); the file
  /// keeps the last contour recorded during the cut, so a resume may cut a few contours again.
  bool state_saved = true;
};

/// Runs the cut; blocks until it ends. `control` may be set from another thread (Ctrl-C).
/// Throws Error before anything moves: bad job folder, profile, URI, a device that cannot be
/// opened, a program the machine refuses, `--resume` with nothing to resume, a state file that
/// cannot be written. Once streaming has begun, the outcome is in the report (and in
/// cut-state.json when it can be written), never an exception: whatever fails on this side
/// (a handler of `on_event` that throws, the disk, descriptors) stops the machine with the beam
/// off (StreamOutcome::host_error) and keeps the resume point.
CutReport run_cut(const CutOptions& options, StreamControl& control,
                  const std::function<void(const CutEvent&)>& on_event = {});

/// The device URI the job's last cut ran on, from its cut-state.json. Throws Error naming the file
/// and what to give instead (--device URI): no job folder, no state, damaged or without a device.
std::string last_cut_device(const std::string& job_dir);

/// Appends one line, after its UTC time, to the job folder's cut.log (as run_cut writes it).
void append_cut_log(const std::string& job_dir, const std::string& line);

}  // namespace crdbrd::device
