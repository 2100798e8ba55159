// The factor graph's residuals (Ceres cost functors), each whitened by its measurement's
// information so that the solver's cost is 1/2 sum |r|^2.
//
// Variables: planar poses p_i = [x_m, y_m, theta_rad] in the local frame (local_frame.h, yaw from
// grid east, kept unwrapped), the wheel scale s (true over configured rolling radius, the hook of
// the speed fusion) and the compass bias b_rad; s and b are one variable each per window, slowly
// varying through the random walk the fixed-lag smoother adds when it marginalises.
//
//   odometry (between) factor, dead reckoning from p_i to p_j: delta = [dx, dy, dtheta] in p_i's
//     frame at configured radius, so the true path is [s dx, s dy, dtheta] (a radius error scales
//     distances, not the wheel gyros' heading change):
//       r = L_odo ( (p_i (+) [s dx, s dy, dtheta]) (-) p_j ),  expressed in p_i's frame
//     with (+) ComposePose (dead_reckoning.h), the same kinematics the dead reckoning integrates.
//   GNSS position factor: r = L_gnss (p_i[x, y] + beta_i - z), under a robust loss (Cauchy or
//     Huber), L_gnss from the receiver's white noise; beta_i is the GNSS error's slow part (a
//     per-node 2-D variable, Gauss-Markov between nodes: GnssBiasFactor). Real receivers' errors are
//     correlated over tens of seconds: taken as white, 5 Hz fixes would be believed 20 times too
//     much, bend the path to the error's wander and fit a wrong wheel scale.
//   compass heading factor: r = wrap(p_i[theta] + b - z_grid) / sigma, z_grid = compass (true
//     north, declination applied) turned to the grid (local_frame.h).
//   prior: the first pose, s and b, and later the marginal prior of everything marginalised:
//       r = J (x - x0) + e,  J^T J = H, J^T e = g  (a linear factor, analytic Jacobian).
//
// Each functor's residual is written once, templated (doubles for the cost, Jets for autodiff);
// the graph evaluates them through AnalyticCostFunction: the residual from the functor on doubles
// (the same bits as autodiff's value part) and the Jacobians by hand (Jacobians(), the equations
// next to each). Autodiff's Jets were a third of a fixed-lag update's instructions (issue 20);
// pose_graph_factors_test checks every Jacobian against autodiff's.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "estimator/dead_reckoning.h"

namespace rimodo::estimator {

// Wraps an angle to (-pi, pi] for doubles and Jets alike.
template <typename T>
T WrapAngleT(const T& a) {
  using std::atan2;
  using std::cos;
  using std::sin;
  return atan2(sin(a), cos(a));
}

// Square root information: L with L^T L = inverse(covariance).
template <int N>
Eigen::Matrix<double, N, N> SqrtInformation(const Eigen::Matrix<double, N, N>& covariance) {
  const Eigen::Matrix<double, N, N> info = covariance.inverse();
  return Eigen::LLT<Eigen::Matrix<double, N, N>>(info).matrixU();
}

// A cost function from a functor F with a residual operator() (F(p_0, ..., p_{k-1}, r)) and
// bool Jacobians(double const* const* p, double** J, int num_blocks) (each J[k] row-major
// NR x N_k, nullptr: not wanted).
template <typename F, int NR, int... Ns>
class AnalyticCostFunction final : public ceres::SizedCostFunction<NR, Ns...> {
 public:
  explicit AnalyticCostFunction(F* f) : f_(f) {}  // takes f
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    if (!Residual(p, r, std::make_index_sequence<sizeof...(Ns)>{})) return false;
    return J == nullptr || f_->Jacobians(p, J, static_cast<int>(sizeof...(Ns)));
  }
  const F& functor() const { return *f_; }

 private:
  template <size_t... I>
  bool Residual(double const* const* p, double* r, std::index_sequence<I...>) const {
    return (*f_)(p[I]..., r);
  }
  std::unique_ptr<F> f_;
};

// out (R x C, row-major) = L (R x R) * in (R x C, row-major); out may be nullptr.
template <int R, int C>
void LeftMultiply(const Eigen::Matrix<double, R, R>& L, const double (&in)[R][C], double* out) {
  if (out == nullptr) return;
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < C; ++j) {
      double v = 0.0;
      for (int k = 0; k < R; ++k) v += L(i, k) * in[k][j];
      out[i * C + j] = v;
    }
  }
}

// The increment as the graph believes it: the translation scaled by s, the turn corrected by
// dpsi (the heading calibration's k dtheta - w_b T), the translation turned by dpsi / 2 (the
// error turned the increment's path evenly over its duration). Written once: the node's initial
// pose and the factor's residual (doubles and Jets).
template <typename T>
void OdometryIncrementCorrected(const double* delta, const T& scale, const T& dpsi, T* d) {
  using std::cos;
  using std::sin;
  const T h = T(0.5) * dpsi, c = cos(h), s = sin(h);
  const T dx = scale * T(delta[0]), dy = scale * T(delta[1]);
  d[0] = c * dx - s * dy;
  d[1] = s * dx + c * dy;
  d[2] = T(delta[2]) + dpsi;
}

struct OdometryFactor {
  OdometryFactor(const Eigen::Vector3d& delta, const Eigen::Matrix3d& covariance, double duration_s = 0.0)
      : delta_(delta), sqrt_info_(SqrtInformation<3>(covariance)), duration_s_(duration_s) {}

  template <typename T>
  bool operator()(const T* p_i, const T* p_j, const T* scale, T* residual) const {
    return Residual(p_i, p_j, scale[0], T(0.0), residual);
  }
  // With the graph's heading calibration c = [k, w_b]: the turn corrected by k dtheta - w_b T.
  template <typename T>
  bool operator()(const T* p_i, const T* p_j, const T* scale, const T* c, T* residual) const {
    return Residual(p_i, p_j, scale[0], c[0] * T(delta_[2]) - c[1] * T(duration_s_), residual);
  }
  template <typename T>
  bool Residual(const T* p_i, const T* p_j, const T& scale, const T& dpsi_b, T* residual) const {
    using std::cos;
    using std::sin;
    T d[3];
    OdometryIncrementCorrected(delta_.data(), scale, dpsi_b, d);
    T pred[3];
    ComposePose(p_i, d, pred);  // the dead reckoning's kinematics
    // The error pred (-) p_j in p_i's frame (the frame the increment's covariance is in).
    const T c = cos(p_i[2]), s = sin(p_i[2]);
    const T ex = pred[0] - p_j[0], ey = pred[1] - p_j[1];
    const T e[3] = {c * ex + s * ey, -s * ex + c * ey, WrapAngleT(pred[2] - p_j[2])};
    for (int r = 0; r < 3; ++r) {
      residual[r] = T(sqrt_info_(r, 0)) * e[0] + T(sqrt_info_(r, 1)) * e[1] + T(sqrt_info_(r, 2)) * e[2];
    }
    return true;
  }
  // With d = the corrected increment (OdometryIncrementCorrected), c, s = cos, sin theta_i:
  //   e_xy = R(theta_i)^T (p_i + R(theta_i) d_xy - p_j),  e_theta = wrap(theta_i + d_theta - theta_j)
  //   de/dp_i = [R^T | (e_y - d_y, -e_x + d_x, 1)^T],  de/dp_j = [-R^T | (0, 0, -1)^T],
  //   de/ds = (C dx0 - S dy0, S dx0 + C dy0, 0) (dx0, dy0 the increment, C, S = cos, sin dpsi/2),
  //   de/dpsi = (-d_y / 2, d_x / 2, 1), dpsi = k dtheta - w_b T: de/dk = de/dpsi dtheta,
  //   de/dw_b = -de/dpsi T;  and r = L e, so every J = L de/d(.).
  bool Jacobians(double const* const* p, double** J, int num_blocks) const {
    const double* p_i = p[0];
    const double* p_j = p[1];
    const double scale = p[2][0];
    const double dpsi = num_blocks == 4 ? p[3][0] * delta_[2] - p[3][1] * duration_s_ : 0.0;
    double d[3];
    OdometryIncrementCorrected(delta_.data(), scale, dpsi, d);
    const double c = std::cos(p_i[2]), s = std::sin(p_i[2]);
    const double dxw = p_i[0] - p_j[0], dyw = p_i[1] - p_j[1];
    const double ex = c * dxw + s * dyw + d[0], ey = -s * dxw + c * dyw + d[1];
    const double de_pi[3][3] = {{c, s, ey - d[1]}, {-s, c, -ex + d[0]}, {0.0, 0.0, 1.0}};
    const double de_pj[3][3] = {{-c, -s, 0.0}, {s, -c, 0.0}, {0.0, 0.0, -1.0}};
    const double C = std::cos(0.5 * dpsi), S = std::sin(0.5 * dpsi);
    const double de_s[3][1] = {{C * delta_[0] - S * delta_[1]}, {S * delta_[0] + C * delta_[1]}, {0.0}};
    LeftMultiply<3, 3>(sqrt_info_, de_pi, J[0]);
    LeftMultiply<3, 3>(sqrt_info_, de_pj, J[1]);
    LeftMultiply<3, 1>(sqrt_info_, de_s, J[2]);
    if (num_blocks == 4) {
      const double de_dpsi[3] = {-0.5 * d[1], 0.5 * d[0], 1.0};
      const double de_c[3][2] = {{de_dpsi[0] * delta_[2], -de_dpsi[0] * duration_s_},
                                 {de_dpsi[1] * delta_[2], -de_dpsi[1] * duration_s_},
                                 {de_dpsi[2] * delta_[2], -de_dpsi[2] * duration_s_}};
      LeftMultiply<3, 2>(sqrt_info_, de_c, J[3]);
    }
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector3d& delta, const Eigen::Matrix3d& covariance) {
    return new AnalyticCostFunction<OdometryFactor, 3, 3, 3, 1>(new OdometryFactor(delta, covariance));
  }
  static ceres::CostFunction* CreateWithHeadingCalibration(const Eigen::Vector3d& delta, const Eigen::Matrix3d& covariance,
                                                           double duration_s) {
    return new AnalyticCostFunction<OdometryFactor, 3, 3, 3, 1, 2>(new OdometryFactor(delta, covariance, duration_s));
  }

  Eigen::Vector3d delta_;
  Eigen::Matrix3d sqrt_info_;
  double duration_s_ = 0.0;
};

// The fix is the antenna's: p_AinW = p_BinW + R(yaw) p_AinB (p_AinB the antenna's lever arm in the
// body frame, x forward and y left of the rear axle; issue 17).
struct GnssFactor {
  GnssFactor(const Eigen::Vector2d& z_m, const Eigen::Matrix2d& covariance, const Eigen::Vector2d& p_AinB_m)
      : z_(z_m), sqrt_info_(SqrtInformation<2>(covariance)), lever_(p_AinB_m) {}
  template <typename T>
  bool operator()(const T* p, const T* bias, T* residual) const {
    using std::cos;
    using std::sin;
    const T c = cos(p[2]), s = sin(p[2]);
    const T ax = p[0] + c * T(lever_[0]) - s * T(lever_[1]), ay = p[1] + s * T(lever_[0]) + c * T(lever_[1]);
    const T ex = ax + bias[0] - T(z_[0]), ey = ay + bias[1] - T(z_[1]);
    residual[0] = T(sqrt_info_(0, 0)) * ex + T(sqrt_info_(0, 1)) * ey;
    residual[1] = T(sqrt_info_(1, 0)) * ex + T(sqrt_info_(1, 1)) * ey;
    return true;
  }
  // de/dp = [[1, 0, -s l_x - c l_y], [0, 1, c l_x - s l_y]], de/dbeta = I; J = L de/d(.).
  bool Jacobians(double const* const* p, double** J, int /*num_blocks*/) const {
    const double c = std::cos(p[0][2]), s = std::sin(p[0][2]);
    const double de_p[2][3] = {{1.0, 0.0, -s * lever_[0] - c * lever_[1]}, {0.0, 1.0, c * lever_[0] - s * lever_[1]}};
    const double de_b[2][2] = {{1.0, 0.0}, {0.0, 1.0}};
    LeftMultiply<2, 3>(sqrt_info_, de_p, J[0]);
    LeftMultiply<2, 2>(sqrt_info_, de_b, J[1]);
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector2d& z_m, const Eigen::Matrix2d& covariance,
                                     const Eigen::Vector2d& p_AinB_m) {
    return new AnalyticCostFunction<GnssFactor, 2, 3, 2>(new GnssFactor(z_m, covariance, p_AinB_m));
  }
  Eigen::Vector2d z_;
  Eigen::Matrix2d sqrt_info_;
  Eigen::Vector2d lever_;
};

// The GNSS error's slow part as a first-order Gauss-Markov process, exactly discretised:
//   beta_j = phi beta_i + w,  phi = exp(-dt / tau),  w ~ N(0, sigma^2 (1 - phi^2) I).
struct GnssBiasFactor {
  GnssBiasFactor(double dt_s, double sigma_m, double tau_s)
      : phi_(std::exp(-dt_s / tau_s)), inv_std_(1.0 / std::max(sigma_m * std::sqrt(1.0 - phi_ * phi_), 1e-4)) {}
  // phi = 0: b_j is a new error, N(0, sigma^2), whatever b_i was (the receiver changed its mode).
  struct Independent {};
  GnssBiasFactor(Independent, double sigma_m) : phi_(0.0), inv_std_(1.0 / sigma_m) {}
  template <typename T>
  bool operator()(const T* bi, const T* bj, T* residual) const {
    residual[0] = T(inv_std_) * (bj[0] - T(phi_) * bi[0]);
    residual[1] = T(inv_std_) * (bj[1] - T(phi_) * bi[1]);
    return true;
  }
  // dr/dbeta_i = -phi / sigma_w I, dr/dbeta_j = 1 / sigma_w I.
  bool Jacobians(double const* const* /*p*/, double** J, int /*num_blocks*/) const {
    if (J[0] != nullptr) {
      const double a = -inv_std_ * phi_;
      J[0][0] = a, J[0][1] = 0.0, J[0][2] = 0.0, J[0][3] = a;
    }
    if (J[1] != nullptr) J[1][0] = inv_std_, J[1][1] = 0.0, J[1][2] = 0.0, J[1][3] = inv_std_;
    return true;
  }
  static ceres::CostFunction* Create(double dt_s, double sigma_m, double tau_s) {
    return new AnalyticCostFunction<GnssBiasFactor, 2, 2, 2>(new GnssBiasFactor(dt_s, sigma_m, tau_s));
  }
  static ceres::CostFunction* CreateIndependent(double sigma_m) {
    return new AnalyticCostFunction<GnssBiasFactor, 2, 2, 2>(new GnssBiasFactor(Independent{}, sigma_m));
  }
  double phi_, inv_std_;
};

struct HeadingFactor {
  HeadingFactor(double yaw_grid_rad, double std_rad) : z_(yaw_grid_rad), inv_std_(1.0 / std_rad) {}
  template <typename T>
  bool operator()(const T* p, const T* bias, T* residual) const {
    residual[0] = T(inv_std_) * WrapAngleT(p[2] + bias[0] - T(z_));
    return true;
  }
  // dr/dp = (0, 0, 1 / sigma), dr/db = 1 / sigma (the wrap's slope is 1).
  bool Jacobians(double const* const* /*p*/, double** J, int /*num_blocks*/) const {
    if (J[0] != nullptr) J[0][0] = 0.0, J[0][1] = 0.0, J[0][2] = inv_std_;
    if (J[1] != nullptr) J[1][0] = inv_std_;
    return true;
  }
  static ceres::CostFunction* Create(double yaw_grid_rad, double std_rad) {
    return new AnalyticCostFunction<HeadingFactor, 1, 3, 1>(new HeadingFactor(yaw_grid_rad, std_rad));
  }
  double z_, inv_std_;
};

// The GNSS course over ground (Doppler velocity's direction) on a node's yaw: no bias, unlike the
// compass: r = wrap(p[theta] - z_grid) / sigma.
struct CourseFactor {
  CourseFactor(double yaw_grid_rad, double std_rad) : z_(yaw_grid_rad), inv_std_(1.0 / std_rad) {}
  template <typename T>
  bool operator()(const T* p, T* residual) const {
    residual[0] = T(inv_std_) * WrapAngleT(p[2] - T(z_));
    return true;
  }
  // dr/dp = (0, 0, 1 / sigma).
  bool Jacobians(double const* const* /*p*/, double** J, int /*num_blocks*/) const {
    if (J[0] != nullptr) J[0][0] = 0.0, J[0][1] = 0.0, J[0][2] = inv_std_;
    return true;
  }
  static ceres::CostFunction* Create(double yaw_grid_rad, double std_rad) {
    return new AnalyticCostFunction<CourseFactor, 1, 3>(new CourseFactor(yaw_grid_rad, std_rad));
  }
  double z_, inv_std_;
};

// A Gaussian on a set of parameter blocks, linear in their deviation from the linearisation point
// x0: r = J (x - x0) + e. Angles (flagged) are differenced wrapped. Analytic Jacobian: J.
class LinearPrior : public ceres::CostFunction {
 public:
  // From the information form: cost 1/2 dx^T H dx + g^T dx (+ const).
  LinearPrior(std::vector<int> block_sizes, Eigen::VectorXd x0, std::vector<bool> is_angle, const Eigen::MatrixXd& H,
              const Eigen::VectorXd& g)
      : x0_(std::move(x0)), is_angle_(std::move(is_angle)) {
    int n = 0;
    for (int b : block_sizes) {
      mutable_parameter_block_sizes()->push_back(b);
      n += b;
    }
    assert(n == x0_.size() && H.rows() == n && g.size() == n);
    // H = V S V^T; J = S^1/2 V^T; e = S^-1/2 V^T g: then J^T J = H and J^T e = g.
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (H + H.transpose()));
    const Eigen::VectorXd s = es.eigenvalues().cwiseMax(0.0);
    const double tol = std::max(1e-12, 1e-12 * s.maxCoeff());
    J_ = Eigen::MatrixXd::Zero(n, n);
    e_ = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n; ++i) {
      if (s[i] <= tol) continue;
      J_.row(i) = std::sqrt(s[i]) * es.eigenvectors().col(i).transpose();
      e_[i] = es.eigenvectors().col(i).dot(g) / std::sqrt(s[i]);
    }
    set_num_residuals(n);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int n = static_cast<int>(x0_.size());
    Eigen::VectorXd dx(n);
    int k = 0;
    for (size_t b = 0; b < parameter_block_sizes().size(); ++b) {
      for (int i = 0; i < parameter_block_sizes()[b]; ++i, ++k) {
        const double d = parameters[b][i] - x0_[k];
        dx[k] = is_angle_[k] ? WrapAngle(d) : d;
      }
    }
    Eigen::Map<Eigen::VectorXd>(residuals, n) = J_ * dx + e_;
    if (jacobians != nullptr) {
      int col = 0;
      for (size_t b = 0; b < parameter_block_sizes().size(); ++b) {
        const int m = parameter_block_sizes()[b];
        if (jacobians[b] != nullptr) {
          Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jacobians[b], n, m) =
              J_.middleCols(col, m);
        }
        col += m;
      }
    }
    return true;
  }
  const Eigen::MatrixXd& J() const { return J_; }
  const Eigen::VectorXd& e() const { return e_; }

 private:
  Eigen::VectorXd x0_;
  std::vector<bool> is_angle_;
  Eigen::MatrixXd J_;
  Eigen::VectorXd e_;
};

}  // namespace rimodo::estimator
