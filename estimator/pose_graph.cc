#include "estimator/pose_graph.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "estimator/pose_graph_factors.h"

namespace rimodo::estimator {

Status PoseGraph::Options::Check() const {
  for (auto [v, name] : {std::pair{gnss_loss_scale, "localization.gnss_loss_scale"},
                         {heading_loss_scale, "PoseGraph::Options::heading_loss_scale (not a config key)"},
                         {scale_prior, "PoseGraph::Options::scale_prior (not a config key)"},
                         {scale_prior_std, "localization.scale_prior_std"},
                         {gnss_bias_std_m, "localization.gnss_bias_std_m"},
                         {gnss_bias_time_s, "localization.gnss_bias_time_s"},
                         {heading_scale_prior_std, "PoseGraph::Options::heading_scale_prior_std (not a config key)"},
                         {heading_rate_bias_prior_std_radps,
                          "PoseGraph::Options::heading_rate_bias_prior_std_radps (not a config key)"},
                         {function_tolerance, "PoseGraph::Options::function_tolerance (not a config key)"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  for (auto [v, name] : {std::pair{scale_walk_per_sqrt_s, "localization.scale_walk_per_sqrt_s"},
                         {compass_bias_walk_per_sqrt_s, "PoseGraph::Options::compass_bias_walk_per_sqrt_s (not a config key)"},
                         {heading_scale_walk_per_sqrt_s, "PoseGraph::Options::heading_scale_walk_per_sqrt_s (not a config key)"},
                         {heading_rate_bias_walk_per_sqrt_s,
                          "PoseGraph::Options::heading_rate_bias_walk_per_sqrt_s (not a config key)"}}) {
    if (!(v >= 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be >= 0, got " + std::to_string(v));
  }
  for (auto [v, name] : {std::pair{antenna_x_m, "localization.antenna_x_m"}, {antenna_y_m, "localization.antenna_y_m"}}) {
    if (!(std::abs(v) <= 10.0)) return MakeError(std::string(name) + ": must be within +-10 m, got " + std::to_string(v));
  }
  if (!(compass_bias_prior_std_rad > 0.0) || !std::isfinite(compass_bias_prior_std_rad)) {
    return MakeError("localization.compass_bias_prior_std_deg: must be > 0, got " +
                     std::to_string(compass_bias_prior_std_rad * 180.0 / M_PI));
  }
  if (!std::isfinite(window_s)) return MakeError("localization.window_s: must be finite (<= 0 for batch)");
  if (batch_max_iterations < 1) return MakeError("localization.batch_max_iterations: must be >= 1");
  if (max_iterations < 1) return MakeError("localization.max_iterations: must be >= 1, got " + std::to_string(max_iterations));
  return Status::Ok();
}

namespace {

// A dense Gauss-Newton system H dx = -g over some parameter blocks, grown factor by factor
// (linearised at the current estimate, robust weights applied) and shrunk by Schur complements.
struct DenseSystem {
  std::vector<double*> vars;
  std::map<double*, int> offset;
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  int dim = 0;

  void AddVariable(ceres::Problem& problem, double* p) {
    if (offset.count(p)) return;
    const int n = problem.ParameterBlockSize(p);
    offset[p] = dim;
    vars.push_back(p);
    dim += n;
    Eigen::MatrixXd H2 = Eigen::MatrixXd::Zero(dim, dim);
    Eigen::VectorXd g2 = Eigen::VectorXd::Zero(dim);
    H2.topLeftCorner(dim - n, dim - n) = H;
    g2.head(dim - n) = g;
    H.swap(H2);
    g.swap(g2);
  }
  void AddFactor(ceres::Problem& problem, ceres::ResidualBlockId rb) {
    std::vector<double*> ps;
    problem.GetParameterBlocksForResidualBlock(rb, &ps);
    for (double* p : ps) AddVariable(problem, p);
    const int nr = problem.GetCostFunctionForResidualBlock(rb)->num_residuals();
    Eigen::VectorXd r(nr);
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(ps.size());
    std::vector<double*> jp(ps.size());
    for (size_t k = 0; k < ps.size(); ++k) {
      J[k].resize(nr, problem.ParameterBlockSize(ps[k]));
      jp[k] = J[k].data();
    }
    double cost = 0.0;
    problem.EvaluateResidualBlock(rb, /*apply_loss_function=*/true, &cost, r.data(), jp.data());
    for (size_t a = 0; a < ps.size(); ++a) {
      const int oa = offset[ps[a]], na = static_cast<int>(J[a].cols());
      g.segment(oa, na) += J[a].transpose() * r;
      for (size_t b = 0; b < ps.size(); ++b) {
        H.block(oa, offset[ps[b]], na, J[b].cols()) += J[a].transpose() * J[b];
      }
    }
  }
  // Eliminates the given blocks: H* = H_rr - H_rm H_mm^-1 H_mr, g* = g_r - H_rm H_mm^-1 g_m.
  void Eliminate(ceres::Problem& problem, const std::vector<double*>& blocks) {
    std::vector<int> m_idx, r_idx;
    std::vector<double*> keep;
    for (double* p : vars) {
      const bool gone = std::find(blocks.begin(), blocks.end(), p) != blocks.end();
      const int o = offset[p], n = problem.ParameterBlockSize(p);
      for (int i = 0; i < n; ++i) (gone ? m_idx : r_idx).push_back(o + i);
      if (!gone) keep.push_back(p);
    }
    const int nm = static_cast<int>(m_idx.size()), nr = static_cast<int>(r_idx.size());
    Eigen::MatrixXd Hmm(nm, nm), Hrm(nr, nm), Hrr(nr, nr);
    Eigen::VectorXd gm(nm), gr(nr);
    for (int i = 0; i < nm; ++i) {
      gm[i] = g[m_idx[i]];
      for (int j = 0; j < nm; ++j) Hmm(i, j) = H(m_idx[i], m_idx[j]);
    }
    for (int i = 0; i < nr; ++i) {
      gr[i] = g[r_idx[i]];
      for (int j = 0; j < nm; ++j) Hrm(i, j) = H(r_idx[i], m_idx[j]);
      for (int j = 0; j < nr; ++j) Hrr(i, j) = H(r_idx[i], r_idx[j]);
    }
    Hmm.diagonal().array() += 1e-9;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(Hmm);
    H = Hrr - Hrm * ldlt.solve(Hrm.transpose());
    g = gr - Hrm * ldlt.solve(gm);
    vars = keep;
    offset.clear();
    dim = 0;
    for (double* p : vars) {
      offset[p] = dim;
      dim += problem.ParameterBlockSize(p);
    }
  }
};

ceres::Problem::Options ProblemOptions() {
  ceres::Problem::Options o;
  o.enable_fast_removal = true;  // marginalisation removes the oldest node every update
  o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // two shared losses, owned here
  return o;
}
}  // namespace

PoseGraph::PoseGraph(const Options& options)
    : options_(options), problem_(std::make_unique<ceres::Problem>(ProblemOptions())) {
  scale_ = options_.scale_prior;
  gnss_loss_.reset(Loss(options_.gnss_loss, options_.gnss_loss_scale));
  heading_loss_.reset(Loss(options_.heading_loss, options_.heading_loss_scale));
}

ceres::LossFunction* PoseGraph::Loss(RobustLoss kind, double scale) {
  switch (kind) {
    case RobustLoss::kNone: return nullptr;
    case RobustLoss::kHuber: return new ceres::HuberLoss(scale);
    case RobustLoss::kCauchy: return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

void PoseGraph::AddFirstNode(TimeNs t_ns, uint64_t id, const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance,
                             const GnssBiasModel* bias) {
  assert(nodes_.empty());
  auto n = std::make_unique<Node>();
  n->t_ns = t_ns;
  n->id = id;
  n->bias_model = bias != nullptr ? *bias : DefaultBiasModel();
  assert(n->bias_model.std_m > 0.0 && n->bias_model.time_s > 0.0);
  for (int i = 0; i < 3; ++i) n->pose[i] = pose[i];
  problem_->AddParameterBlock(n->pose, 3);
  problem_->AddParameterBlock(n->gnss_bias, 2);
  problem_->AddParameterBlock(&scale_, 1);
  problem_->AddParameterBlock(&compass_bias_, 1);
  // The prior on [p_0, beta_0, s, b (, w_b)]: a LinearPrior like the marginal priors that replace it.
  const int dim = has_heading_calibration() ? 9 : 7;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
  H.topLeftCorner<3, 3>() = covariance.inverse();
  H(3, 3) = H(4, 4) = 1.0 / (n->bias_model.std_m * n->bias_model.std_m);
  H(5, 5) = 1.0 / (options_.scale_prior_std * options_.scale_prior_std);
  H(6, 6) = 1.0 / (options_.compass_bias_prior_std_rad * options_.compass_bias_prior_std_rad);
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(dim);
  x0.head<7>() << pose[0], pose[1], pose[2], 0.0, 0.0, options_.scale_prior, 0.0;
  std::vector<bool> is_angle(dim, false);
  is_angle[2] = true;
  if (has_heading_calibration()) {
    problem_->AddParameterBlock(heading_calib_, 2);
    H(7, 7) = 1.0 / (options_.heading_scale_prior_std * options_.heading_scale_prior_std);
    H(8, 8) = 1.0 / (options_.heading_rate_bias_prior_std_radps * options_.heading_rate_bias_prior_std_radps);
    Track(problem_->AddResidualBlock(new LinearPrior({3, 2, 1, 1, 2}, x0, is_angle, H, Eigen::VectorXd::Zero(dim)), nullptr,
                               std::vector<double*>{n->pose, n->gnss_bias, &scale_, &compass_bias_, heading_calib_}));
  } else {
    Track(problem_->AddResidualBlock(new LinearPrior({3, 2, 1, 1}, x0, is_angle, H, Eigen::VectorXd::Zero(dim)), nullptr,
                               n->pose, n->gnss_bias, &scale_, &compass_bias_));
  }
  nodes_.push_back(std::move(n));
}

void PoseGraph::AddNode(uint64_t id, const OdometryIncrement& odometry, const Eigen::Vector3d* initial_pose,
                        const GnssBiasModel* bias) {
  assert(!nodes_.empty());
  const Node& prev = *nodes_.back();
  auto n = std::make_unique<Node>();
  n->t_ns = odometry.t1_ns;
  n->id = id;
  n->bias_model = bias != nullptr ? *bias : prev.bias_model;
  assert(n->bias_model.std_m > 0.0 && n->bias_model.time_s > 0.0);
  // Within one regime beta_j = phi beta_i + w (Gauss-Markov); across a change it is new: phi = 0.
  const bool same_regime = n->bias_model.regime == prev.bias_model.regime;
  const double T = ToSeconds(odometry.t1_ns - odometry.t0_ns);
  double d[3];
  const double dpsi = has_heading_calibration() ? heading_calib_[0] * odometry.delta[2] - heading_calib_[1] * T : 0.0;
  OdometryIncrementCorrected(odometry.delta.data(), scale_, dpsi, d);
  ComposePose(prev.pose, d, n->pose);
  if (initial_pose != nullptr) {
    for (int k = 0; k < 3; ++k) n->pose[k] = (*initial_pose)[k];
  }
  const double dt = ToSeconds(odometry.t1_ns - prev.t_ns);
  const double phi = same_regime ? std::exp(-std::max(dt, 0.0) / n->bias_model.time_s) : 0.0;
  n->gnss_bias[0] = phi * prev.gnss_bias[0];
  n->gnss_bias[1] = phi * prev.gnss_bias[1];
  problem_->AddParameterBlock(n->pose, 3);
  problem_->AddParameterBlock(n->gnss_bias, 2);
  if (has_heading_calibration()) {
    Track(problem_->AddResidualBlock(OdometryFactor::CreateWithHeadingCalibration(odometry.delta, odometry.covariance, T), nullptr,
                               const_cast<double*>(prev.pose), n->pose, &scale_, heading_calib_));
  } else {
    Track(problem_->AddResidualBlock(OdometryFactor::Create(odometry.delta, odometry.covariance), nullptr,
                               const_cast<double*>(prev.pose), n->pose, &scale_));
  }
  Track(problem_->AddResidualBlock(same_regime ? GnssBiasFactor::Create(std::max(dt, 0.0), n->bias_model.std_m, n->bias_model.time_s)
                                         : GnssBiasFactor::CreateIndependent(n->bias_model.std_m),
                             nullptr, const_cast<double*>(prev.gnss_bias), n->gnss_bias));
  nodes_.push_back(std::move(n));
}

void PoseGraph::AddGnss(const Eigen::Vector2d& p_local_m, const Eigen::Matrix2d& covariance) {
  assert(!nodes_.empty());
  Track(problem_->AddResidualBlock(GnssFactor::Create(p_local_m, covariance, Eigen::Vector2d(options_.antenna_x_m, options_.antenna_y_m)),
                             gnss_loss_.get(), nodes_.back()->pose,
                             nodes_.back()->gnss_bias));
}

void PoseGraph::AddHeading(double yaw_grid_rad, double std_rad) {
  assert(!nodes_.empty() && std_rad > 0.0);
  Track(problem_->AddResidualBlock(HeadingFactor::Create(yaw_grid_rad, std_rad), heading_loss_.get(), nodes_.back()->pose,
                             &compass_bias_));
}

void PoseGraph::AddCourse(double yaw_grid_rad, double std_rad) {
  assert(!nodes_.empty() && std_rad > 0.0);
  Track(problem_->AddResidualBlock(CourseFactor::Create(yaw_grid_rad, std_rad), heading_loss_.get(), nodes_.back()->pose));
}

ceres::ResidualBlockId PoseGraph::Track(ceres::ResidualBlockId id) {
  added_[id] = next_added_++;
  chain_bound_ = false;
  ChainSolver::Factor f;
  f.cost = problem_->GetCostFunctionForResidualBlock(id);
  f.loss = problem_->GetLossFunctionForResidualBlock(id);
  std::vector<double*> blocks;
  problem_->GetParameterBlocksForResidualBlock(id, &blocks);
  assert(blocks.size() <= f.blocks.size());
  f.num_blocks = static_cast<int>(std::min(blocks.size(), f.blocks.size()));
  std::copy_n(blocks.begin(), f.num_blocks, f.blocks.begin());
  chain_ids_.push_back(id);
  chain_factors_.push_back(f);
  return id;
}

Status PoseGraph::BindChain() {
  if (chain_bound_) return Status::Ok();
  chain_nodes_.clear();
  for (const auto& n : nodes_) chain_nodes_.push_back({n->pose, n->gnss_bias});
  std::array<ChainSolver::Global, 3> globals{{{&scale_, 1}, {&compass_bias_, 1}, {heading_calib_, 2}}};
  Status s = chain_.Bind(chain_nodes_, std::span(globals.data(), has_heading_calibration() ? 3 : 2), chain_factors_);
  chain_bound_ = s.ok();
  return s;
}

void PoseGraph::InAddedOrder(std::vector<ceres::ResidualBlockId>* blocks) const {
  std::sort(blocks->begin(), blocks->end(), [this](ceres::ResidualBlockId a, ceres::ResidualBlockId b) {
    const auto ia = added_.find(a), ib = added_.find(b);
    assert(ia != added_.end() && ib != added_.end());
    return ia->second < ib->second;
  });
  blocks->erase(std::unique(blocks->begin(), blocks->end()), blocks->end());
}

void PoseGraph::MarginaliseOldest() {
  assert(nodes_.size() >= 2);
  Node& m = *nodes_.front();
  // The factors on the oldest node (its pose and its GNSS bias), each once, linearised.
  std::vector<ceres::ResidualBlockId> blocks, more;
  problem_->GetResidualBlocksForParameterBlock(m.pose, &blocks);
  problem_->GetResidualBlocksForParameterBlock(m.gnss_bias, &more);
  for (auto rb : more) {
    if (std::find(blocks.begin(), blocks.end(), rb) == blocks.end()) blocks.push_back(rb);
  }
  InAddedOrder(&blocks);  // Ceres lists them by address: the sums' order, and so the bits, would vary
  DenseSystem sys;
  sys.AddVariable(*problem_, m.pose);
  sys.AddVariable(*problem_, m.gnss_bias);
  for (auto rb : blocks) sys.AddFactor(*problem_, rb);
  // Schur complement: the oldest node out; what it knew stays as a prior on its neighbours.
  sys.Eliminate(*problem_, {m.pose, m.gnss_bias});
  const int nr = sys.dim;
  Eigen::MatrixXd Hs = sys.H;
  Eigen::VectorXd gs = sys.g;
  // The slow variables' random walk over the interval: Sigma* += Q dt (mean unchanged).
  const double dt = ToSeconds(nodes_[1]->t_ns - m.t_ns);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(nr);
  if (sys.offset.count(&scale_)) q[sys.offset[&scale_]] = options_.scale_walk_per_sqrt_s * options_.scale_walk_per_sqrt_s * dt;
  if (sys.offset.count(&compass_bias_)) {
    q[sys.offset[&compass_bias_]] = options_.compass_bias_walk_per_sqrt_s * options_.compass_bias_walk_per_sqrt_s * dt;
  }
  if (sys.offset.count(heading_calib_)) {
    const int o = sys.offset[heading_calib_];
    q[o] = options_.heading_scale_walk_per_sqrt_s * options_.heading_scale_walk_per_sqrt_s * dt;
    q[o + 1] = options_.heading_rate_bias_walk_per_sqrt_s * options_.heading_rate_bias_walk_per_sqrt_s * dt;
  }
  if (q.squaredNorm() > 0.0) {
    Eigen::LDLT<Eigen::MatrixXd> ldlt(Hs);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
      const Eigen::VectorXd mu = -ldlt.solve(gs);  // the prior's mean offset
      Eigen::MatrixXd sigma = ldlt.solve(Eigen::MatrixXd::Identity(nr, nr));
      sigma.diagonal() += q;
      Hs = sigma.inverse();
      gs = -Hs * mu;
    }
  }
  std::vector<int> sizes;
  std::vector<bool> is_angle;
  Eigen::VectorXd x0(nr);
  for (double* p : sys.vars) {
    const int n = problem_->ParameterBlockSize(p), o = sys.offset[p];
    sizes.push_back(n);
    for (int i = 0; i < n; ++i) {
      x0[o + i] = p[i];
      is_angle.push_back(n == 3 && i == 2);  // a pose's theta
    }
  }
  // Every residual on the oldest node (the old prior included) goes first, one by one in the order
  // they were added: Ceres removes a parameter block's residuals in address order, each by a swap
  // with the last, and the solver's row order (so its sums) would follow the heap's.
  for (auto rb : blocks) {
    problem_->RemoveResidualBlock(rb);
    added_.erase(rb);
  }
  // The same blocks out of the chain solver's list (they are the oldest: near its front).
  size_t kept = 0;
  for (size_t i = 0; i < chain_ids_.size(); ++i) {
    if (std::find(blocks.begin(), blocks.end(), chain_ids_[i]) != blocks.end()) continue;
    chain_ids_[kept] = chain_ids_[i];
    chain_factors_[kept] = chain_factors_[i];
    ++kept;
  }
  chain_ids_.resize(kept);
  chain_factors_.resize(kept);
  problem_->RemoveParameterBlock(m.pose);
  problem_->RemoveParameterBlock(m.gnss_bias);
  Track(problem_->AddResidualBlock(new LinearPrior(sizes, x0, is_angle, Hs, gs), nullptr, sys.vars));
  nodes_.pop_front();
  ++marginalised_total_;
}

PoseGraph::Summary PoseGraph::Solve(int iterations, bool marginals_next) {
  Summary out;
  if (nodes_.empty()) return out;
  if (options_.window_s > 0.0) {
    const TimeNs horizon = nodes_.back()->t_ns - static_cast<TimeNs>(options_.window_s * 1e9);
    while (nodes_.size() >= 2 && nodes_.front()->t_ns < horizon) {
      MarginaliseOldest();
      ++out.marginalised;
    }
  }
  const int max_iterations =
      iterations > 0 ? iterations : options_.window_s > 0.0 ? options_.max_iterations : options_.batch_max_iterations;
  if (options_.window_s > 0.0 && options_.fixed_lag_solver == Options::FixedLagSolver::kChain) {
    const Status bound = BindChain();
    assert(bound.ok());  // every factor of this graph joins a node to itself or its successor
    if (bound.ok()) {
      ChainSolver::Options co;
      co.max_iterations = max_iterations;
      co.function_tolerance = options_.function_tolerance;
      co.keep_linearisation = marginals_next;
      const ChainSolver::Summary cs = chain_.Solve(co);
      out.iterations = cs.iterations;
      out.usable = cs.usable;
      out.initial_cost = cs.initial_cost;
      out.final_cost = cs.final_cost;
      return out;
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = options_.function_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem_.get(), &summary);
  out.iterations = static_cast<int>(summary.iterations.size());
  out.usable = summary.IsSolutionUsable();
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  return out;
}

Expected<PoseGraph::Marginals> PoseGraph::NewestMarginals() {
  if (nodes_.empty()) return MakeError("pose graph: empty");
  // The newest node's marginal by eliminating the chain from the oldest node forward (a filter's
  // pass over the smoothed linearisation): O(window) small dense steps instead of a sparse
  // factorisation of the whole window. Exact for this graph's chain structure.
  if (Status bound = BindChain(); !bound.ok()) return MakeError(bound.message());
  auto m = chain_.NewestMarginal();
  if (!m) return MakeError(m.error());
  Marginals out;
  out.pose_covariance = m->newest.topLeftCorner<3, 3>();
  auto stdev = [&](int k) { return std::sqrt(std::max(0.0, m->globals(k, k))); };
  out.scale_std = stdev(m->global_offset[0]);
  out.compass_bias_std = stdev(m->global_offset[1]);
  if (has_heading_calibration()) {
    out.heading_scale_std = stdev(m->global_offset[2]);
    out.heading_rate_bias_std = stdev(m->global_offset[2] + 1);
  }
  return out;
}

Expected<PoseGraph::Marginals> PoseGraph::NewestMarginalsByCeres() {
  if (nodes_.empty()) return MakeError("pose graph: empty");
  ceres::Covariance::Options co;
  co.num_threads = 1;
  co.apply_loss_function = true;
  ceres::Covariance cov(co);
  double* p = nodes_.back()->pose;
  std::vector<std::pair<const double*, const double*>> blocks{{p, p}, {&scale_, &scale_}, {&compass_bias_, &compass_bias_}};
  if (has_heading_calibration()) blocks.push_back({heading_calib_, heading_calib_});
  if (!cov.Compute(blocks, problem_.get())) return MakeError("pose graph: covariance is rank deficient");
  Marginals m;
  double c[9];
  cov.GetCovarianceBlock(p, p, c);
  m.pose_covariance = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c);
  double v;
  cov.GetCovarianceBlock(&scale_, &scale_, &v);
  m.scale_std = std::sqrt(std::max(0.0, v));
  cov.GetCovarianceBlock(&compass_bias_, &compass_bias_, &v);
  m.compass_bias_std = std::sqrt(std::max(0.0, v));
  if (has_heading_calibration()) {
    double c2[4];
    cov.GetCovarianceBlock(heading_calib_, heading_calib_, c2);
    m.heading_scale_std = std::sqrt(std::max(0.0, c2[0]));
    m.heading_rate_bias_std = std::sqrt(std::max(0.0, c2[3]));
  }
  return m;
}

}  // namespace rimodo::estimator
