// The fault injector (issue 16): mutates a candump log of rimodo's inputs (what `rimodo sim` writes
// as DIR/input.log, or a recorded drive) as a faulty sensor, ECU, gateway or attacker would, so
// that the redundancy checks can be tested and benchmarked (`rimodo inject`, `rimodo sim --fault`,
// `make bench-integrity`).
//
// A fault is written KIND[:TARGET]@START[:DURATION][=MAGNITUDE]:
//   START     seconds after the log's first frame at which the fault begins
//   DURATION  seconds it lasts (default: to the log's end); one-shot kinds take none
//   TARGET    which inputs it hits (default per kind, below):
//               left, right    one wheel's WHEEL_GYRO_* and WHEEL_ACCEL_* frames
//               wheels         both wheels' frames
//               speedo         the car's speedometer (the config's [vehicle] speedometer_message)
//               gnss           GNSS_FIX, GNSS_STATUS, GNSS_VEL
//               compass        INS_HEADING
//               yaw-rate       the car's yaw-rate sensor (the config's [vehicle] yaw_rate_message)
//               inputs         all of the above
//   MAGNITUDE  a number whose meaning is the kind's (default below)
// e.g. "gyro-zero:left@20:10", "speedo-scale@20:10=5", "clock-step@20", "gnss-jump@20:10=100".
//
// The kinds, with their targets (default first) and magnitudes:
//   Value faults: the frame is decoded, its values changed and re-encoded with a CORRECT CRC and a
//   COUNTER that keeps its message's sequence (the faulty ECU, or an attacker, computes the E2E
//   protection: rimodo must catch these by redundancy, not by CRC).
//   swap-wheels     wheels       the left wheel's gyro and accelerometer frames go out as the right
//                                wheel's messages and vice versa (sides swapped in the wiring or config)
//   axle-sign       left|right   the sensor as if mounted the other way round (turned 180 deg about its x
//                                axis): gyro and accelerometer y and z negated, so GYRO_Z and the
//                                rotation of gravity on x/y run backwards
//   gyro-zero       left|right|wheels  the gyro reads 0 rad/s on all axes
//   gyro-stuck      left|right|wheels  the gyro's three axes held at their values at onset
//   gyro-noise      left|right|wheels  white noise of std MAGNITUDE rad/s (default 2) added to each axis
//   gyro-drift      left|right|wheels  a bias ramp on GYRO_Z: MAGNITUDE rad/s per second since onset
//                                (default 0.02)
//   wheel-slip      left|right|wheels  the wheel spins faster than the ground (ice): GYRO_Z times
//                                MAGNITUDE (default 1.3); the accelerometer is left as it is
//   speedo-zero     speedo       the speedometer reads 0 km/h
//   speedo-stuck    speedo       the speedometer held at its reading at onset
//   speedo-scale    speedo       the speedometer off by MAGNITUDE % (default +10), in whole km/h
//   gnss-jump       gnss         each GNSS_FIX moved by MAGNITUDE m (default 50) in one (seeded) direction
//   compass-stuck   compass      INS_HEADING held at its values at onset
//   yaw-rate-stuck  yaw-rate     the yaw-rate sensor held at its reading at onset
//   yaw-rate-drift  yaw-rate     an offset ramp on the yaw-rate sensor: MAGNITUDE signal units (deg/s
//                                in e2o_dbw.dbc) per second since onset (default 0.1: 1 deg/s after
//                                10 s, under the rate check's margin)
//   forged-payload  inputs|any   every signal but CRC and COUNTER drawn at random within its DBC range,
//                                re-signed
//   Transport faults: the protection itself is what is wrong.
//   counter-jump    inputs|any   payload intact, CRC correct, but each frame's COUNTER MAGNITUDE (default 4)
//                                ahead of where it should be, cumulatively: every frame is a jump
//   duplicate       inputs|any   every frame sent twice, the copy with the same COUNTER (a repeat)
//   random-payload  inputs|any   every frame's bytes random, NOT re-signed (about 1 in 256 passes CRC-8)
//   bad-crc         inputs|any   the CRC byte corrupted (xor a random non-zero byte)
//   silence         inputs|any   every frame dropped (the sender's COUNTER runs on: the first frame
//                                after the silence shows the jump)
//   gnss-outage     gnss         the receiver sends nothing (as the simulator models an outage)
//   Time faults (one-shot: no DURATION):
//   future-stamp    inputs|any   the first frame at or after START stamped MAGNITUDE s (default 1000)
//                                later than it was received
//   clock-step      inputs       every stamp from START on MAGNITUDE s (default 1000) later
//
// The output is in receive order: frames sorted by the time they were on the bus (stable, so that
// frames with one stamp keep their order); only the time faults write a stamp that differs from it.
// Once a message's frame has been re-encoded, every later frame of that message is renumbered
// (COUNTER and CRC) so that the sequence runs on without a jump, keeping the gaps of the original
// (lost frames stay lost). Same log, faults and seed: the same frames, byte for byte.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "can/frame.h"
#include "can/messages/message_catalog.h"
#include "common/expected.h"

namespace rimodo::sim {

enum class FaultKind {
  kSwapWheels,
  kAxleSign,
  kGyroZero,
  kGyroStuck,
  kGyroNoise,
  kGyroDrift,
  kWheelSlip,
  kSpeedoZero,
  kSpeedoStuck,
  kSpeedoScale,
  kGnssJump,
  kCompassStuck,
  kYawRateStuck,
  kYawRateDrift,
  kForgedPayload,
  kCounterJump,
  kDuplicate,
  kRandomPayload,
  kBadCrc,
  kSilence,
  kGnssOutage,
  kFutureStamp,
  kClockStep,
};

enum class FaultTarget { kLeft, kRight, kWheels, kSpeedometer, kGnss, kCompass, kYawRate, kInputs };

// The spelling of the syntax above ("gyro-zero", "left").
const char* ToString(FaultKind kind);
const char* ToString(FaultTarget target);
// Every kind, in the order of the table above.
std::vector<FaultKind> AllFaultKinds();
// future-stamp and clock-step: they happen once and take no duration.
bool IsOneShot(FaultKind kind);
// The kind's default target and magnitude (NaN: the kind has none).
FaultTarget DefaultTarget(FaultKind kind);
double DefaultMagnitude(FaultKind kind);

struct FaultSpec {
  static constexpr double kToTheEnd = std::numeric_limits<double>::infinity();
  FaultKind kind = FaultKind::kGyroZero;
  FaultTarget target = FaultTarget::kLeft;
  double start_s = 0.0;              // after the log's first frame
  double duration_s = kToTheEnd;     // one-shot kinds: kToTheEnd
  double magnitude = NAN;            // NaN: DefaultMagnitude(kind)
  // Back to the syntax, with every default spelled out ("gyro-zero:left@20:10").
  std::string ToString() const;
};

// Parses KIND[:TARGET]@START[:DURATION][=MAGNITUDE]. An error (ErrorKind::kUsage) quotes the text
// and says which part is wrong: an unknown kind or target (with the known ones), a target the kind
// cannot hit, a START < 0 or DURATION <= 0 or a magnitude out of range, a DURATION on a one-shot kind.
Expected<FaultSpec> ParseFaultSpec(std::string_view text);

// What one fault did.
struct FaultEffect {
  std::string spec;                // FaultSpec::ToString()
  uint64_t frames_changed = 0;     // payload (or identifier) rewritten
  uint64_t frames_dropped = 0;
  uint64_t frames_added = 0;
  uint64_t frames_restamped = 0;   // time faults
  double first_s = NAN, last_s = NAN;  // the frames it touched, after the log's first frame
};

struct InjectionResult {
  std::vector<can::TimedFrame> frames;  // in receive order (see above)
  // When each frame was on the bus (frames[i] at received_ns[i]): its stamp but for the time faults.
  std::vector<can::TimeNs> received_ns;
  std::vector<FaultEffect> effects;     // one per fault, in order
  // Frames the faults did not touch whose COUNTER (and CRC) were renumbered after a re-encoded one,
  // to keep the sequence.
  uint64_t frames_renumbered = 0;
  // One line per fault, then the renumbering: "gyro-zero:left@20:10: 2000 changed, ..." (no newline at the end).
  std::string Summary() const;
};

// Applies `faults` in order to `log` (a candump log of the inputs, in receive order), with the
// message schema bound to the DBCs the log was made with. A fault that starts after the log's last
// frame is an error (ErrorKind::kUsage, naming the fault and the log's length): it would do nothing.
// Randomness (noise, random payloads, the jump's direction) comes from `seed` only.
Expected<InjectionResult> InjectFaults(const std::vector<can::TimedFrame>& log, const messages::Catalog& catalog,
                                       const std::vector<FaultSpec>& faults, uint64_t seed);

// Reads the candump log `in`, injects, writes `out` (the same path is allowed: the log is read
// whole first). A malformed line of `in` is an input error naming file:line.
Expected<InjectionResult> InjectFaultsIntoLog(const std::filesystem::path& in, const std::filesystem::path& out,
                                              const messages::Catalog& catalog, const std::vector<FaultSpec>& faults,
                                              uint64_t seed);

}  // namespace rimodo::sim
