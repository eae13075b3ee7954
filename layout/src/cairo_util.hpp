#pragma once
/// \file cairo_util.hpp
/// Private to crdbrd::layout: owning pointers for Cairo objects, a write callback that collects
/// a surface's bytes in a string, and the status check every renderer uses.
#include <cairo.h>

#include <memory>
#include <string>

#include "crdbrd/planner/error.hpp"

namespace crdbrd::layout::detail {

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using ContextPtr = std::unique_ptr<cairo_t, ContextDeleter>;

/// cairo_write_func_t appending to the std::string passed as closure.
inline cairo_status_t append_to_string(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

/// Throws Error(write_failed) naming `what` when Cairo reports a failure.
inline void check(cairo_status_t status, const char* what) {
  if (status != CAIRO_STATUS_SUCCESS)
    throw Error(ExitCode::write_failed, std::string(what) + ": Cairo failed: " + cairo_status_to_string(status));
}

}  // namespace crdbrd::layout::detail
