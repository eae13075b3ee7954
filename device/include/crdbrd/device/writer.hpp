#pragma once
/// \file writer.hpp
/// The program writers: pure string builders over a MachineProgram, sharing one number formatter.
#include <string>

#include "crdbrd/device/program.hpp"

namespace crdbrd::device {

/// G-code for GRBL 1.1 in laser mode: `G21 G90`, `M4` (dynamic power) once at the start, the beam
/// switched by S and G0/G1 (no M3/M4/M5 between contours: they force a planner sync), S within
/// the profile's max S ($30), optional M8/M9 air assist, `M5` at the end. Every line is shorter
/// than GRBL's 80 characters; comments hold no real-time characters (? ! ~) and no byte >= 0x80.
std::string to_gcode(const MachineProgram& program);

/// HPGL for cut plotters: `IN;`, `SP`, `VS` (cm/s), `FS`, `PU`/`PD` in plotter units (the
/// profile's units per mm), `PU;SP0;` at the end. One command per line.
std::string to_hpgl(const MachineProgram& program);

/// The program in the profile's language.
std::string program_text(const MachineProgram& program);

}  // namespace crdbrd::device
