// SecOC on frames (dbc/secoc.h): the sender's side appends an authenticator frame to each frame
// of an authenticated message; the receiver's gate holds such a frame until its authenticator
// comes and lets it through only if the MAC fits and the freshness is new.
//
//   SecOcGate gate(directory, std::move(cmac));
//   released.clear();
//   if (gate.Offer(frame, &released) == SecOcGate::Route::kNotAuthenticated) use(frame);
//   for (const auto& f : released) use(f);       // authentic, in the order they were sent
//
// A frame nobody can authenticate (a forgery: a doubled GYRO_Z with its CRC and COUNTER made
// right) is held, never authenticated, and dropped when newer frames of its message push it out.
// A forged frame slipped in between a genuine frame and its authenticator does not cost the
// genuine one: the authenticator is matched against every held frame of its message.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <vector>

#include "can/frame.h"
#include "dbc/secoc.h"

namespace rimodo::can {

class SecOcFrameSigner {
 public:
  SecOcFrameSigner(const dbc::SecOcDirectory& directory, dbc::Cmac cmac, uint64_t first_freshness = 1);
  // The authenticator frame for `frame` if its message is authenticated (nullopt if not; an error
  // once the freshness counter ran out).
  Expected<std::optional<Frame>> AuthFor(const Frame& frame);
  uint64_t next_freshness() const { return signer_.next_freshness(); }

 private:
  const dbc::SecOcDirectory& directory_;
  dbc::SecOcSigner signer_;
};

struct SecOcGateCounters {
  uint64_t held = 0;           // frames of authenticated messages taken in
  uint64_t authentic = 0;      // released
  uint64_t unauthenticated = 0;  // held frames dropped without their authenticator (forged, or it was lost)
  uint64_t bad_mac = 0;        // authenticator frames that fit none of the held frames
  uint64_t replayed = 0;       // authenticator frames whose freshness was not new
  uint64_t bad_auth_frame = 0; // authenticator frames of a wrong length or an unknown AUTH_PDU
};

class SecOcGate {
 public:
  enum class Route {
    kNotAuthenticated,  // not an authenticated message nor an authenticator: the caller goes on with it
    kHeld,              // held until its authenticator comes
    kAuthFrame,         // an authenticator, consumed (what it authenticated is in `released`)
  };
  struct Options {
    size_t held_per_message = 4;  // frames of one message waiting for their authenticator
  };

  SecOcGate(const dbc::SecOcDirectory& directory, dbc::Cmac cmac, Options options);

  Route Offer(const TimedFrame& frame, std::vector<TimedFrame>* released);
  // Offer, then `use` the frame itself if it is not authenticated, or each frame it proved.
  template <typename Use>
  Route Pass(const TimedFrame& frame, Use&& use) {
    released_.clear();
    const Route route = Offer(frame, &released_);
    if (route == Route::kNotAuthenticated) {
      use(frame);
    } else {
      for (const TimedFrame& f : released_) use(f);
    }
    return route;
  }

  const SecOcGateCounters& counters() const { return counters_; }
  dbc::SecOcVerifier& verifier() { return verifier_; }
  const dbc::SecOcVerifier& verifier() const { return verifier_; }

 private:
  const dbc::SecOcDirectory& directory_;
  dbc::SecOcVerifier verifier_;
  Options options_;
  std::map<const dbc::SecOcDirectory::Entry*, std::deque<TimedFrame>> held_;
  std::vector<TimedFrame> released_;
  SecOcGateCounters counters_;
};

}  // namespace rimodo::can
