#include "estimator/chain_solver.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <string>

namespace rimodo::estimator {

namespace {
constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;  // Ceres's LM defaults
constexpr double kMaxRadius = 1e16, kMinRadius = 1e-32;
constexpr double kRidge = 1e-9;  // on the eliminated blocks of the marginals (as the Schur step had)

// The inverse of a symmetric positive definite 5x5 block by its Cholesky factor, in plain loops
// (Eigen's LLT solves go through its blocked triangular solvers, slow at this size). false: not
// positive definite.
bool InvertSpd(const Eigen::Matrix<double, 5, 5>& S, Eigen::Matrix<double, 5, 5>* inv) {
  constexpr int n = 5;
  double L[n][n] = {};
  for (int j = 0; j < n; ++j) {
    double d = S(j, j);
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0.0)) return false;
    L[j][j] = std::sqrt(d);
    for (int i = j + 1; i < n; ++i) {
      double v = S(i, j);
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v / L[j][j];
    }
  }
  // M = L^-1 (lower triangular), then S^-1 = M' M.
  double M[n][n] = {};
  for (int j = 0; j < n; ++j) {
    M[j][j] = 1.0 / L[j][j];
    for (int i = j + 1; i < n; ++i) {
      double v = 0.0;
      for (int k = j; k < i; ++k) v -= L[i][k] * M[k][j];
      M[i][j] = v / L[i][i];
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j <= i; ++j) {
      double v = 0.0;
      for (int k = i; k < n; ++k) v += M[k][i] * M[k][j];
      (*inv)(i, j) = (*inv)(j, i) = v;
    }
  }
  return true;
}

// out(oa.., ob..) += A' B for row-major A (nr x NA) and B (nr x NB), block sizes known at compile
// time (unrolled), the residual count not. kMirror: out(ob.., oa..) += B' A too (a block pair on
// one node or on the globals: both halves of a symmetric matrix); kSelf: B is A (a block with
// itself), its upper triangle computed and mirrored. Each entry is the same sum in the same order
// as computed on its own, so the bits do not depend on which half was computed.
enum class Half { kOne, kMirror, kSelf };

template <int NA, int NB, Half kHalf, typename Out>
void AddAtBFixed(const double* A, const double* B, int nr, int oa, int ob, Out& out) {
  double v[NA][NB] = {};
  for (int k = 0; k < nr; ++k) {
    for (int i = 0; i < NA; ++i) {
      for (int j = kHalf == Half::kSelf ? i : 0; j < NB; ++j) v[i][j] += A[k * NA + i] * B[k * NB + j];
    }
  }
  for (int i = 0; i < NA; ++i) {
    for (int j = kHalf == Half::kSelf ? i : 0; j < NB; ++j) {
      out(oa + i, ob + j) += v[i][j];
      if (kHalf == Half::kMirror || (kHalf == Half::kSelf && j != i)) out(ob + j, oa + i) += v[i][j];
    }
  }
}

template <int NA, Half kHalf, typename Out>
void AddAtBRows(const double* A, const double* B, int nb, int nr, int oa, int ob, Out& out) {
  switch (nb) {
    case 1: return AddAtBFixed<NA, 1, kHalf>(A, B, nr, oa, ob, out);
    case 2: return AddAtBFixed<NA, 2, kHalf>(A, B, nr, oa, ob, out);
    default: return AddAtBFixed<NA, 3, kHalf>(A, B, nr, oa, ob, out);
  }
}

template <Half kHalf, typename Out>
void AddAtB(const double* A, int na, const double* B, int nb, int nr, int oa, int ob, Out& out) {
  static_assert(ChainSolver::kMaxBlockSize == 3);
  if constexpr (kHalf == Half::kSelf) {  // na == nb
    switch (na) {
      case 1: return AddAtBFixed<1, 1, kHalf>(A, B, nr, oa, ob, out);
      case 2: return AddAtBFixed<2, 2, kHalf>(A, B, nr, oa, ob, out);
      default: return AddAtBFixed<3, 3, kHalf>(A, B, nr, oa, ob, out);
    }
  } else {
    switch (na) {
      case 1: return AddAtBRows<1, kHalf>(A, B, nb, nr, oa, ob, out);
      case 2: return AddAtBRows<2, kHalf>(A, B, nb, nr, oa, ob, out);
      default: return AddAtBRows<3, kHalf>(A, B, nb, nr, oa, ob, out);
    }
  }
}
}  // namespace

void ChainSolver::Normal::Reset(size_t n, int global_dim) {
  D.resize(n);
  U.resize(n);
  B.resize(n);
  g.resize(n);
  for (size_t i = 0; i < n; ++i) {
    D[i].setZero();
    U[i].setZero();
    B[i].setZero();
    g[i].setZero();
  }
  C.setZero();
  for (int k = global_dim; k < kMaxGlobalDim; ++k) C(k, k) = 1.0;
  gG.setZero();
}

Status ChainSolver::Bind(std::span<const Node> nodes, std::span<const Global> globals, std::span<const Factor> factors) {
  if (nodes.empty()) return MakeError("chain solver: no nodes");
  nodes_.assign(nodes.begin(), nodes.end());
  globals_.assign(globals.begin(), globals.end());
  lookup_.clear();
  for (size_t i = 0; i < nodes_.size(); ++i) {
    lookup_.push_back({nodes_[i].pose, Location{static_cast<int>(i), 0, 3}});
    lookup_.push_back({nodes_[i].gnss_bias, Location{static_cast<int>(i), 3, 2}});
  }
  global_dim_ = 0;
  for (const Global& gl : globals_) {
    if (gl.size < 1 || global_dim_ + gl.size > kMaxGlobalDim) return MakeError("chain solver: globals beyond 4 values");
    lookup_.push_back({gl.block, Location{-1, global_dim_, gl.size}});
    global_dim_ += gl.size;
  }
  std::sort(lookup_.begin(), lookup_.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  factors_.resize(factors.size());
  for (size_t f = 0; f < factors.size(); ++f) {
    const Factor& in = factors[f];
    BoundFactor& out = factors_[f];
    out.factor = &in;
    if (in.num_blocks < 1 || in.num_blocks > kMaxBlocks || in.cost->num_residuals() > kMaxResiduals) {
      return MakeError("chain solver: factor " + std::to_string(f) + " is larger than the chain's factors");
    }
    int first = -1, last = -1;
    for (int k = 0; k < in.num_blocks; ++k) {
      const auto it = std::lower_bound(lookup_.begin(), lookup_.end(), in.blocks[k],
                                       [](const auto& e, const double* p) { return e.first < p; });
      if (it == lookup_.end() || it->first != in.blocks[k]) {
        return MakeError("chain solver: factor " + std::to_string(f) + " touches a block that is not in the chain");
      }
      if (it->second.size != in.cost->parameter_block_sizes()[k]) {
        return MakeError("chain solver: factor " + std::to_string(f) + ": block size differs from its cost function's");
      }
      out.at[k] = it->second;
      if (it->second.stage >= 0) {
        first = first < 0 ? it->second.stage : std::min(first, it->second.stage);
        last = std::max(last, it->second.stage);
      }
    }
    if (last - first > 1) {
      return MakeError("chain solver: factor " + std::to_string(f) + " joins nodes " + std::to_string(first) + " and " +
                       std::to_string(last) + ", not neighbours");
    }
  }
  const size_t n = nodes_.size();
  normal_[0].Reset(n, global_dim_);
  normal_[1].Reset(n, global_dim_);
  Sinv_.resize(n);
  Bs_.resize(n);
  gs_.resize(n);
  dx_.resize(n);
  saved_.resize(n * kNodeDim + static_cast<size_t>(global_dim_));
  linearised_at_.resize(saved_.size());
  linearised_ = -1;
  return Status::Ok();
}

bool ChainSolver::Evaluate(Normal* normal, double* cost) const {
  if (normal != nullptr) normal->Reset(nodes_.size(), global_dim_);
  double total = 0.0;
  std::array<double, kMaxResiduals> r{};
  std::array<std::array<double, kMaxResiduals * kMaxBlockSize>, kMaxBlocks> jac{};
  std::array<double*, kMaxBlocks> jac_ptr{};
  for (int k = 0; k < kMaxBlocks; ++k) jac_ptr[k] = jac[k].data();
  for (const BoundFactor& bf : factors_) {
    const Factor& f = *bf.factor;
    const int nr = f.cost->num_residuals();
    if (!f.cost->Evaluate(f.blocks.data(), r.data(), normal != nullptr ? jac_ptr.data() : nullptr)) return false;
    double sq = 0.0;
    for (int i = 0; i < nr; ++i) sq += r[i] * r[i];
    // Ceres's corrector (internal/ceres/corrector.cc): a robust loss rho(s) as a rescaled
    // least-squares term, r <- (sqrt(rho') / (1 - alpha)) r, J <- sqrt(rho') (I - alpha r r' / s) J,
    // alpha = 1 - sqrt(1 + 2 s rho'' / rho'), the second-order term kept only where rho'' > 0.
    double sqrt_rho1 = 1.0, residual_scaling = 1.0, alpha_sq_norm = 0.0;
    if (f.loss != nullptr) {
      double rho[3];
      f.loss->Evaluate(sq, rho);
      total += 0.5 * rho[0];
      sqrt_rho1 = std::sqrt(rho[1]);
      if (sq == 0.0 || rho[2] <= 0.0) {
        residual_scaling = sqrt_rho1;
      } else {
        const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq * rho[2] / rho[1]);
        residual_scaling = sqrt_rho1 / (1.0 - alpha);
        alpha_sq_norm = alpha / sq;
      }
    } else {
      total += 0.5 * sq;
    }
    if (normal == nullptr) continue;
    // The corrected Jacobians, row-major nr x size each.
    std::array<std::array<double, kMaxResiduals * kMaxBlockSize>, kMaxBlocks>& J = jac;
    if (f.loss != nullptr) {
      for (int k = 0; k < f.num_blocks; ++k) {
        const int m = bf.at[k].size;
        double* Jk = J[k].data();
        if (alpha_sq_norm != 0.0) {
          for (int c = 0; c < m; ++c) {
            double rtj = 0.0;
            for (int i = 0; i < nr; ++i) rtj += r[i] * Jk[i * m + c];
            for (int i = 0; i < nr; ++i) Jk[i * m + c] -= alpha_sq_norm * r[i] * rtj;
          }
        }
        for (int i = 0; i < nr * m; ++i) Jk[i] *= sqrt_rho1;
      }
      for (int i = 0; i < nr; ++i) r[i] *= residual_scaling;
    }
    for (int a = 0; a < f.num_blocks; ++a) {
      const Location& la = bf.at[a];
      const double* Ja = J[a].data();
      double* g = la.stage >= 0 ? normal->g[la.stage].data() + la.offset : normal->gG.data() + la.offset;
      for (int c = 0; c < la.size; ++c) {
        double v = 0.0;
        for (int i = 0; i < nr; ++i) v += Ja[i * la.size + c] * r[i];
        g[c] += v;
      }
      for (int b = 0; b < f.num_blocks; ++b) {
        const Location& lb = bf.at[b];
        const double* Jb = J[b].data();
        // A pair within one node or within the globals: once, both halves written (a block with
        // itself: its upper triangle); b < a there was written with a < b.
        const bool same = la.stage == lb.stage;
        if (same && b < a) continue;
        if (la.stage >= 0 && same) {
          if (a == b) {
            AddAtB<Half::kSelf>(Ja, la.size, Jb, lb.size, nr, la.offset, lb.offset, normal->D[la.stage]);
          } else {
            AddAtB<Half::kMirror>(Ja, la.size, Jb, lb.size, nr, la.offset, lb.offset, normal->D[la.stage]);
          }
        } else if (la.stage >= 0 && lb.stage == la.stage + 1) {
          AddAtB<Half::kOne>(Ja, la.size, Jb, lb.size, nr, la.offset, lb.offset, normal->U[la.stage]);
        } else if (la.stage >= 0 && lb.stage < 0) {
          AddAtB<Half::kOne>(Ja, la.size, Jb, lb.size, nr, la.offset, lb.offset, normal->B[la.stage]);
        } else if (same) {  // both globals
          if (a == b) {
            AddAtB<Half::kSelf>(Ja, la.size, Jb, lb.size, nr, la.offset, lb.offset, normal->C);
          } else {
            AddAtB<Half::kMirror>(Ja, la.size, Jb, lb.size, nr, la.offset, lb.offset, normal->C);
          }
        }
        // The other pairs (a later node with an earlier one, a global with a node) are the
        // transposes of blocks kept above.
      }
    }
  }
  if (!std::isfinite(total)) return false;
  *cost = total;
  return true;
}

bool ChainSolver::SolveLinear(const Normal& h, double radius) {
  assert(radius > 0.0);
  const size_t n = nodes_.size();
  // The damping D^2 = clamp(diag(J^T J)) / radius (Ceres's LevenbergMarquardtStrategy).
  auto damp = [radius](auto& M) {
    for (int k = 0; k < M.rows(); ++k) M(k, k) += std::clamp(M(k, k), kMinDiagonal, kMaxDiagonal) / radius;
  };
  MatG Ct = h.C;
  damp(Ct);  // the padding's rows too: its gradient is 0, so its step stays 0
  VecG gGt = h.gG;
  Mat5 S = h.D[0];
  damp(S);
  Mat5G Bt = h.B[0];
  Vec5 gt = h.g[0];
  // Forward: eliminate node i; its neighbour and the border take the Schur complement.
  for (size_t i = 0; i < n; ++i) {
    if (!InvertSpd(S, &Sinv_[i])) return false;
    Bs_[i] = Bt;
    gs_[i] = gt;
    const Mat5G SiB = Sinv_[i] * Bt;
    Ct.noalias() -= Bt.transpose() * SiB;
    gGt.noalias() -= SiB.transpose() * gt;
    if (i + 1 < n) {
      const Mat5 X = Sinv_[i] * h.U[i];  // S_i^-1 U_i
      S = h.D[i + 1];
      damp(S);
      S.noalias() -= h.U[i].transpose() * X;
      Bt = h.B[i + 1];
      Bt.noalias() -= X.transpose() * Bs_[i];
      gt = h.g[i + 1];
      gt.noalias() -= X.transpose() * gs_[i];
    }
  }
  const Eigen::LLT<MatG> lltG(Ct);
  if (lltG.info() != Eigen::Success) return false;
  dxG_ = -lltG.solve(gGt);
  // Backward: S_i dx_i + U_i dx_{i+1} + B~_i dx_G = -g~_i.
  for (size_t k = n; k-- > 0;) {
    Vec5 rhs = -gs_[k];
    rhs.noalias() -= Bs_[k] * dxG_;
    if (k + 1 < n) rhs.noalias() -= h.U[k] * dx_[k + 1];
    dx_[k] = Sinv_[k] * rhs;
  }
  for (const Vec5& d : dx_) {
    if (!d.allFinite()) return false;
  }
  return dxG_.allFinite();
}

double ChainSolver::ModelCostChange(const Normal& h) const {
  double gdx = 0.0, dHd = 0.0;
  const size_t n = nodes_.size();
  for (size_t i = 0; i < n; ++i) {
    gdx += h.g[i].dot(dx_[i]);
    dHd += dx_[i].dot(h.D[i] * dx_[i]);
    if (i + 1 < n) dHd += 2.0 * dx_[i].dot(h.U[i] * dx_[i + 1]);
    dHd += 2.0 * dx_[i].dot(h.B[i] * dxG_);
  }
  gdx += h.gG.dot(dxG_);  // the padding's step is 0
  dHd += dxG_.dot(h.C * dxG_);
  return -(gdx + 0.5 * dHd);
}

void ChainSolver::SaveState() {
  size_t k = 0;
  for (const Node& nd : nodes_) {
    for (int j = 0; j < 3; ++j) saved_[k++] = nd.pose[j];
    for (int j = 0; j < 2; ++j) saved_[k++] = nd.gnss_bias[j];
  }
  for (const Global& gl : globals_) {
    for (int j = 0; j < gl.size; ++j) saved_[k++] = gl.block[j];
  }
}

void ChainSolver::MarkLinearised(int k) {
  size_t i = 0;
  for (const Node& nd : nodes_) {
    for (int j = 0; j < 3; ++j) linearised_at_[i++] = nd.pose[j];
    for (int j = 0; j < 2; ++j) linearised_at_[i++] = nd.gnss_bias[j];
  }
  for (const Global& gl : globals_) {
    for (int j = 0; j < gl.size; ++j) linearised_at_[i++] = gl.block[j];
  }
  linearised_ = k;
}

bool ChainSolver::LinearisedHere() const {
  if (linearised_ < 0) return false;
  // Bits, not values: the marginal must be what evaluating anew would give.
  auto same = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  size_t i = 0;
  for (const Node& nd : nodes_) {
    for (int j = 0; j < 3; ++j) {
      if (!same(linearised_at_[i++], nd.pose[j])) return false;
    }
    for (int j = 0; j < 2; ++j) {
      if (!same(linearised_at_[i++], nd.gnss_bias[j])) return false;
    }
  }
  for (const Global& gl : globals_) {
    for (int j = 0; j < gl.size; ++j) {
      if (!same(linearised_at_[i++], gl.block[j])) return false;
    }
  }
  return true;
}

void ChainSolver::RestoreState() {
  size_t k = 0;
  for (const Node& nd : nodes_) {
    for (int j = 0; j < 3; ++j) nd.pose[j] = saved_[k++];
    for (int j = 0; j < 2; ++j) nd.gnss_bias[j] = saved_[k++];
  }
  for (const Global& gl : globals_) {
    for (int j = 0; j < gl.size; ++j) gl.block[j] = saved_[k++];
  }
}

void ChainSolver::Step() {
  for (size_t i = 0; i < nodes_.size(); ++i) {
    for (int j = 0; j < 3; ++j) nodes_[i].pose[j] += dx_[i][j];
    for (int j = 0; j < 2; ++j) nodes_[i].gnss_bias[j] += dx_[i][3 + j];
  }
  int o = 0;
  for (const Global& gl : globals_) {
    for (int j = 0; j < gl.size; ++j) gl.block[j] += dxG_[o + j];
    o += gl.size;
  }
}

ChainSolver::Summary ChainSolver::Solve(const Options& options) {
  assert(options.max_iterations >= 1);
  Summary s;
  int cur = 0;
  double cost = 0.0;
  s.iterations = 1;
  linearised_ = -1;
  if (nodes_.empty() || !Evaluate(&normal_[cur], &cost)) return s;
  bool linearised = true;  // normal_[cur] is of the current values
  s.usable = true;
  s.initial_cost = s.final_cost = cost;
  // Warm-started from the last solution. The window has directions the data hardly pin (a common
  // shift of the poses against the GNSS bias, held by the priors alone), and the damping of 1e-4
  // diag(J^T J) walks along them a few centimetres a step: a fixed-lag update takes its 4 steps
  // nearly always, each kept with rho ~ 1 (Ceres's did the same).
  // Options::initial_trust_region_radius says why the trust region is not carried over.
  double radius = options.initial_trust_region_radius;
  double decrease_factor = 2.0;
  assert(radius > 0.0);
  for (int step = 0; step < options.max_iterations; ++step) {
    const Normal& h = normal_[cur];
    double gmax = h.gG.cwiseAbs().maxCoeff();
    for (const Vec5& gi : h.g) gmax = std::max(gmax, gi.cwiseAbs().maxCoeff());
    if (gmax <= options.gradient_tolerance) {
      s.converged = true;
      break;
    }
    ++s.iterations;
    bool accepted = false;
    double new_cost = 0.0;
    const bool last = step + 1 == options.max_iterations;
    if (SolveLinear(h, radius)) {
      const double model_change = ModelCostChange(h);
      double dx_norm2 = dxG_.head(global_dim_).squaredNorm(), x_norm2 = 0.0;
      for (const Vec5& d : dx_) dx_norm2 += d.squaredNorm();
      SaveState();
      for (double v : saved_) x_norm2 += v * v;
      Step();
      // The candidate's linearisation is computed with its cost unless this is the last step:
      // a step is kept far more often than not.
      const bool ok = Evaluate(last && !options.keep_linearisation ? nullptr : &normal_[1 - cur], &new_cost);
      if (ok && model_change > 0.0 && (cost - new_cost) / model_change > options.min_relative_decrease) {
        accepted = true;
        const double rho = (cost - new_cost) / model_change;
        radius = std::min(kMaxRadius, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3)));
        decrease_factor = 2.0;
        const bool small_step = std::sqrt(dx_norm2) <= options.parameter_tolerance * (std::sqrt(x_norm2) + options.parameter_tolerance);
        const bool small_change = std::abs(cost - new_cost) <= options.function_tolerance * cost;
        cost = new_cost;
        ++s.successful_steps;
        cur = 1 - cur;
        linearised = !last || options.keep_linearisation;
        if (small_step || small_change) {
          s.converged = true;
          break;
        }
      } else {
        RestoreState();
      }
    }
    if (!accepted) {
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      if (radius < kMinRadius) break;
      if (last) break;
    } else if (last) {
      break;
    }
  }
  s.final_cost = cost;
  if (linearised) MarkLinearised(cur);
  return s;
}

Expected<ChainSolver::Marginal> ChainSolver::NewestMarginal() {
  if (nodes_.empty()) return MakeError("chain solver: no nodes");
  last_marginal_reused_ = LinearisedHere();
  if (!last_marginal_reused_) {
    double cost = 0.0;
    if (!Evaluate(&normal_[0], &cost)) return MakeError("chain solver: the factors do not evaluate");
    MarkLinearised(0);
  }
  const Normal& h = normal_[linearised_];
  // Eliminate nodes 0..n-2 (ridge 1e-9); what stays is the information of [x_{n-1}, globals].
  const size_t n = nodes_.size();
  MatG Ct = h.C;
  Mat5 S = h.D[0];
  Mat5G Bt = h.B[0];
  Mat5 Sinv;
  for (size_t i = 0; i + 1 < n; ++i) {
    S.diagonal().array() += kRidge;
    if (!InvertSpd(S, &Sinv)) return MakeError("pose graph: information is not positive definite");
    Ct.noalias() -= Bt.transpose() * (Sinv * Bt);
    const Mat5 X = Sinv * h.U[i];
    const Mat5G Bprev = Bt;
    S = h.D[i + 1];
    S.noalias() -= h.U[i].transpose() * X;
    Bt = h.B[i + 1];
    Bt.noalias() -= X.transpose() * Bprev;
  }
  constexpr int m = kNodeDim + kMaxGlobalDim;
  Eigen::Matrix<double, m, m> I;
  I.topLeftCorner<kNodeDim, kNodeDim>() = S;
  I.topRightCorner<kNodeDim, kMaxGlobalDim>() = Bt;
  I.bottomLeftCorner<kMaxGlobalDim, kNodeDim>() = Bt.transpose();
  I.bottomRightCorner<kMaxGlobalDim, kMaxGlobalDim>() = Ct;
  const Eigen::LDLT<Eigen::Matrix<double, m, m>> ldlt(I);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return MakeError("pose graph: information is not positive definite");
  const Eigen::Matrix<double, m, m> cov = ldlt.solve(Eigen::Matrix<double, m, m>::Identity());
  Marginal out;
  out.newest = cov.topLeftCorner<kNodeDim, kNodeDim>();
  out.globals = cov.bottomRightCorner<kMaxGlobalDim, kMaxGlobalDim>();
  int o = 0;
  for (size_t k = 0; k < globals_.size(); ++k) {
    out.global_offset[k] = o;
    o += globals_[k].size;
  }
  return out;
}

}  // namespace rimodo::estimator
