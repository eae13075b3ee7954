#pragma once
/// \file browser_harness.hpp
/// The browser tests' harness (tests/station/browser, tests/editor/browser): node scripts that
/// drive Debian's chromium through playwright-core (from npm, in the harness folder's
/// node_modules), each printing a JSON line last. Whether they can run here, and running one.
/// Header-only.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "child_process.hpp"

namespace crdbrd::test_support {

/// The browser the scripts drive: $CHROMIUM, else Debian's.
inline std::string chromium() { return env_or("CHROMIUM", "/usr/bin/chromium"); }

/// Empty when node, chromium and the harness' playwright-core are there; else what is missing.
inline std::string missing_browser(const std::filesystem::path& harness) {
  const std::filesystem::path playwright = harness / "node_modules/playwright-core";
  int code = 0;
  run_capture("command -v node >/dev/null 2>&1", code);
  if (code == 0 && std::filesystem::exists(chromium()) && std::filesystem::exists(playwright)) return "";
  return "needs node, " + chromium() + " and " + playwright.string() +
         ": run scripts/setup.sh (installs chromium and runs npm ci there)";
}

/// Runs one of the harness' scripts; its printed output goes to the test output, its last JSON
/// line is returned (ok false with the text when there is none).
inline nlohmann::json run_script(const std::filesystem::path& harness, const std::string& script,
                                 const std::string& arguments, int& code) {
  const std::string cmd = "cd '" + harness.string() + "' && CHROMIUM='" + chromium() + "' node " + script + " " +
                          arguments + " 2>&1";
  const std::string text = run_capture(cmd, code);
  std::printf("%s", text.c_str());
  const std::size_t brace = text.rfind("\n{") == std::string::npos ? text.find('{') : text.rfind("\n{") + 1;
  if (brace == std::string::npos) return {{"ok", false}, {"error", "no JSON from " + script + ": " + text}};
  try {
    return nlohmann::json::parse(text.substr(brace));
  } catch (const nlohmann::json::exception&) {
    return {{"ok", false}, {"error", "bad JSON from " + script + ": " + text}};
  }
}

}  // namespace crdbrd::test_support

/// At the start of a browser test: skips it when the browser (or the harness at HARNESS, a path)
/// is missing, with what is missing; in CI (scripts/setup.sh ran) that is a failure, not a skip.
#define REQUIRE_BROWSER(HARNESS)                                                         \
  do {                                                                                   \
    const std::string why = ::crdbrd::test_support::missing_browser(HARNESS);            \
    if (!why.empty() && std::getenv("CI")) FAIL() << "CI: " << why;                      \
    if (!why.empty()) GTEST_SKIP() << why;                                               \
  } while (0)
