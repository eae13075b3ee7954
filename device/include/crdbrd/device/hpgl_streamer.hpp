#pragma once
/// \file hpgl_streamer.hpp
/// Streams an HPGL program to a cut plotter over any Transport: XON/XOFF honoured or the buffer
/// polled with ESC . B, chunked writes, progress, abort (stop sending, `PU;SP0;`).
#include <chrono>
#include <functional>
#include <string>

#include "crdbrd/device/program.hpp"
#include "crdbrd/device/stream.hpp"
#include "crdbrd/device/transport.hpp"
#include "crdbrd/device/writer.hpp"

namespace crdbrd::device {

struct HpglStreamOptions {
  enum class Flow { xon_xoff, buffer_query /* ESC . B */, none } flow = Flow::xon_xoff;
  std::size_t chunk_bytes = 64;
  std::chrono::milliseconds stall_timeout{10000};  ///< XOFF held, or no ESC . B answer, this long: timeout
};

class HpglStreamer {
 public:
  explicit HpglStreamer(Transport& transport, HpglStreamOptions options = {});
  StreamResult stream(const MachineProgram& program, const ProgramText& text, StreamControl& control,
                      const std::function<void(const Progress&)>& on_progress = {});

 private:
  Transport& t_;
  HpglStreamOptions options_;
};

}  // namespace crdbrd::device
