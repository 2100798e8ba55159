#include "estimator/odometry_preintegrator.h"

#include <cassert>
#include <cmath>
#include <string>

namespace rimodo::estimator {

Status OdometryPreintegrator::Options::Check() const {
  if (!(paper_ratio > 0.0) || !std::isfinite(paper_ratio)) {
    return MakeError("OdometryPreintegrator::Options::paper_ratio (not a config key): must be > 0, got " + std::to_string(paper_ratio));
  }
  if (!(min_std_m > 0.0) || !std::isfinite(min_std_m)) {
    return MakeError("OdometryPreintegrator::Options::min_std_m (not a config key): must be > 0, got " + std::to_string(min_std_m));
  }
  if (!(min_std_rad > 0.0) || !std::isfinite(min_std_rad)) {
    return MakeError("OdometryPreintegrator::Options::min_std_rad (not a config key): must be > 0, got " + std::to_string(min_std_rad));
  }
  return Status::Ok();
}

namespace {
DeadReckoning::Options IncrementOptions() { return {}; }  // StepUnicycle only: track and ratio unused
}  // namespace

OdometryPreintegrator::OdometryPreintegrator(const Options& options) : options_(options), dr_(IncrementOptions()) {
}

void OdometryPreintegrator::Start(TimeNs t_ns) {
  started_ = true;
  t0_ns_ = t_ns_ = t_ns;
  dr_.Reset(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
  have_last_ = false;
}

void OdometryPreintegrator::Add(TimeNs t_ns, double ds_m, double dtheta_rad, const Eigen::Matrix2d& Q) {
  assert(started_);
  if (t_ns <= t_ns_) t_ns = t_ns_;  // out of order: a zero-length step at the current end
  if (have_last_) dr_.StepUnicycle(last_.ds, last_.dtheta, last_.Q);
  last_ = Step{t_ns_, t_ns, ds_m, dtheta_rad, Q};
  have_last_ = true;
  t_ns_ = t_ns;
}

void OdometryPreintegrator::AddUnknownMotion(double position_var_m2, double yaw_var_rad2) {
  assert(started_ && position_var_m2 >= 0.0 && yaw_var_rad2 >= 0.0);
  if (have_last_) {
    dr_.StepUnicycle(last_.ds, last_.dtheta, last_.Q);
    last_ = Step{t_ns_, t_ns_, 0.0, 0.0, Eigen::Matrix2d::Zero()};  // an empty step still to split
  }
  dr_.Reset(dr_.pose(), dr_.covariance() + Eigen::Vector3d(position_var_m2, position_var_m2, yaw_var_rad2).asDiagonal().toDenseMatrix());
}

OdometryIncrement OdometryPreintegrator::Finish(const DeadReckoning& dr, TimeNs t0, TimeNs t1) const {
  OdometryIncrement inc;
  inc.t0_ns = t0;
  inc.t1_ns = t1;
  inc.delta = dr.pose();
  inc.distance_m = dr.distance_m();
  const double fx = options_.min_std_m, fth = options_.min_std_rad;
  if (options_.noise == OdometryNoise::kPropagated) {
    inc.covariance = dr.covariance();
    inc.covariance(0, 0) += fx * fx;
    inc.covariance(1, 1) += fx * fx;
    inc.covariance(2, 2) += fth * fth;
  } else {
    // The paper: "each relative odometry factor is given a variance of 10 % of the value".
    const double r = options_.paper_ratio;
    const Eigen::Vector3d sd(std::max(r * std::abs(inc.delta[0]), fx), std::max(r * std::abs(inc.delta[1]), fx),
                             std::max(r * std::abs(inc.delta[2]), fth));
    inc.covariance = sd.cwiseProduct(sd).asDiagonal();
  }
  return inc;
}

OdometryIncrement OdometryPreintegrator::Current() const {
  DeadReckoning dr = dr_;
  if (have_last_) dr.StepUnicycle(last_.ds, last_.dtheta, last_.Q);
  return Finish(dr, t0_ns_, t_ns_);
}

OdometryIncrement OdometryPreintegrator::Cut(TimeNs t_cut_ns) {
  assert(started_);
  DeadReckoning dr = dr_;
  Step rest{};
  bool have_rest = false;
  if (have_last_) {
    const TimeNs t_cut = std::clamp(t_cut_ns, last_.t0_ns, last_.t1_ns);
    const double span = static_cast<double>(last_.t1_ns - last_.t0_ns);
    const double alpha = span > 0.0 ? static_cast<double>(t_cut - last_.t0_ns) / span : 1.0;  // the paper's interpolation
    dr.StepUnicycle(alpha * last_.ds, alpha * last_.dtheta, alpha * last_.Q);
    rest = Step{t_cut, last_.t1_ns, (1.0 - alpha) * last_.ds, (1.0 - alpha) * last_.dtheta, (1.0 - alpha) * last_.Q};
    have_rest = rest.t1_ns > rest.t0_ns || rest.ds != 0.0;
    t_cut_ns = t_cut;
  } else {
    t_cut_ns = t_ns_;
  }
  OdometryIncrement inc = Finish(dr, t0_ns_, t_cut_ns);
  // The next increment starts at the cut with the rest of the split step.
  const TimeNs end = t_ns_;
  Start(t_cut_ns);
  if (have_rest) {
    last_ = rest;
    have_last_ = true;
    t_ns_ = end;
  }
  return inc;
}

}  // namespace rimodo::estimator
