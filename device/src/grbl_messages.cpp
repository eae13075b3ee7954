// GRBL 1.1's error and alarm codes, decoded for the operator (after doc/markdown/interface.md and
// doc/csv/error_codes_en_US.csv, alarm_codes_en_US.csv of the Grbl project).
#include "crdbrd/device/grbl_streamer.hpp"
#include "grbl_link.hpp"

namespace crdbrd::device {

namespace {

const char* const kErrors[] = {
    "unknown",
    "expected command letter: a G-code word without its letter",                        // 1
    "bad number format: a missing or malformed value",                                   // 2
    "invalid statement: a '$' system command not recognized or supported",               // 3
    "value < 0: a negative value where a positive one is expected",                      // 4
    "setting disabled: homing is not enabled in the settings",                           // 5
    "value < 3 usec: the step pulse must be longer than 3 microseconds",                 // 6
    "EEPROM read fail: settings restored to defaults",                                   // 7
    "not idle: a '$' command that needs GRBL to be idle",                                // 8
    "G-code lock: G-code is locked out during an alarm or a jog",                         // 9
    "homing not enabled: soft limits need homing",                                       // 10
    "line overflow: too many characters in the line, not executed",                      // 11
    "step rate > 30 kHz: a setting makes the step rate too high",                        // 12
    "check door: the safety door is open",                                               // 13
    "line length exceeded: build info or startup line too long for the EEPROM",          // 14
    "travel exceeded: the jog target is outside the machine's travel",                   // 15
    "invalid jog command: no '=' or a prohibited G-code",                                // 16
    "setting disabled: laser mode needs PWM output",                                     // 17
    "unknown", "unknown",                                                                // 18, 19
    "unsupported command: an unsupported or invalid G-code in the block",                // 20
    "modal group violation: two G-codes of the same modal group in the block",           // 21
    "undefined feed rate: no feed rate set",                                             // 22
    "invalid G-code: the command needs an integer value",                                // 23
    "invalid G-code: two commands in the block need axis words",                         // 24
    "invalid G-code: a word is repeated in the block",                                   // 25
    "invalid G-code: no axis words for a command that needs them",                       // 26
    "invalid G-code: invalid line number",                                               // 27
    "invalid G-code: a required value word is missing",                                  // 28
    "invalid G-code: G59.x work coordinate systems are not supported",                   // 29
    "invalid G-code: G53 only with G0 and G1",                                           // 30
    "invalid G-code: axis words that no command uses",                                   // 31
    "invalid G-code: G2/G3 arcs need at least one in-plane axis word",                   // 32
    "invalid G-code: the motion target is invalid",                                      // 33
    "invalid G-code: invalid arc radius",                                                // 34
    "invalid G-code: G2/G3 arcs need at least one in-plane offset word",                 // 35
    "invalid G-code: unused value words in the block",                                   // 36
    "invalid G-code: G43.1 tool length offset not on the tool length axis",              // 37
    "invalid G-code: tool number above the maximum",                                     // 38
};

const char* const kAlarms[] = {
    "unknown",
    "hard limit triggered: the position is likely lost, re-homing is recommended",               // 1
    "soft limit: a motion target exceeds the machine's travel (position kept)",                  // 2
    "reset while in motion: the position may be lost, re-homing is recommended",                 // 3
    "probe fail: the probe is not in the expected initial state",                                // 4
    "probe fail: the probe did not contact the workpiece",                                       // 5
    "homing fail: reset during the homing cycle",                                                // 6
    "homing fail: the safety door was opened during homing",                                     // 7
    "homing fail: the pull-off did not clear the limit switch",                                  // 8
    "homing fail: no limit switch found within the search distance",                            // 9
    "homing fail: the second limit switch of a dual axis was not found",                         // 10
};

}  // namespace

const char* grbl_error_message(int code) {
  return code >= 1 && code <= 38 ? kErrors[code] : "unknown";
}

const char* grbl_alarm_message(int code) {
  return code >= 1 && code <= 10 ? kAlarms[code] : "unknown";
}

namespace grbl {

std::string decode(const std::string& reply) {
  const bool alarm = starts_with(reply, "ALARM:");
  const int code = std::atoi(reply.c_str() + 6);  // after "ALARM:" or "error:"
  return reply + " (" + (alarm ? grbl_alarm_message(code) : grbl_error_message(code)) + ")";
}

}  // namespace grbl

}  // namespace crdbrd::device
