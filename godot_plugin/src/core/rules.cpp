#include "rules.h"

#include <algorithm>
#include <cmath>

namespace aip {

double geom_lowest_point(const mjModel* p_m, const mjData* p_d, int p_g) {
  const double* R = p_d->geom_xmat + 9 * p_g;  // row 2 is the world-z row
  const double* s = p_m->geom_size + 3 * p_g;
  const double rz[3] = {std::fabs(R[6]), std::fabs(R[7]), std::fabs(R[8])};
  double extent;
  switch (p_m->geom_type[p_g]) {
    case mjGEOM_SPHERE: extent = s[0]; break;
    case mjGEOM_CAPSULE: extent = s[0] + s[1] * rz[2]; break;
    case mjGEOM_BOX: extent = rz[0] * s[0] + rz[1] * s[1] + rz[2] * s[2]; break;
    case mjGEOM_CYLINDER: extent = s[0] * std::sqrt(std::clamp(1 - rz[2] * rz[2], 0.0, 1.0)) + s[1] * rz[2]; break;
    case mjGEOM_ELLIPSOID: {
      const double e[3] = {rz[0] * s[0], rz[1] * s[1], rz[2] * s[2]};
      extent = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
      break;
    }
    default: extent = p_m->geom_rbound[p_g];
  }
  return p_d->geom_xpos[3 * p_g + 2] - extent;
}

void balance_torque(const BalanceAssist& p_a, double p_mass, double p_gravity, const double* p_com, const double* p_support,
                    const double* p_quat, const double* p_w_local, double* r_torque) {
  r_torque[0] = r_torque[1] = r_torque[2] = 0;
  if (p_a.strength <= 0) return;
  // The lean: from the midpoint of the feet to the centre of mass.
  const double dx = p_com[0] - p_support[0], dy = p_com[1] - p_support[1];
  const double height = std::max(rules::kAssistMinHeightM, p_com[2] - p_support[2]);
  const double off = std::sqrt(dx * dx + dy * dy);
  const double free_off = height * std::tan(p_a.free_lean_deg * M_PI / 180.0);
  if (!(off > free_off)) return;
  // Gravity's moment about the support of the weight's part beyond the free lean is
  // (off - free_off) M g about the horizontal axis across the lean: (-dy, dx) / off.
  const double moment = p_a.strength * (off - free_off) * p_mass * p_gravity;
  const double axis[2] = {-dy / off, dx / off};
  // Tipping rate: the root's angular velocity about that axis, damped as a pendulum of mass M and
  // length h held by the assist's stiffness s M g h would be: c = 2 zeta sqrt(s M g h * M h^2).
  double w[3];
  mju_rotVecQuat(w, p_w_local, p_quat);
  const double tipping = w[0] * axis[0] + w[1] * axis[1];
  const double c = 2 * p_a.damping_ratio * p_mass * height * std::sqrt(p_a.strength * p_gravity * height);
  const double torque = -moment - c * std::max(0.0, tipping);  // resist tipping further, not recovering
  r_torque[0] = torque * axis[0];
  r_torque[1] = torque * axis[1];
}

void puppet_root_wrench(const PuppetDriveGains& p_g, double p_mass, double p_gravity, const double* p_pos,
                        const double* p_quat, const double* p_lin_vel, const double* p_w_local, const double* p_target_pos,
                        const double* p_target_quat, const double* p_target_lin_vel, const double* p_target_w_local,
                        double* r_force, double* r_torque) {
  const double omega = 2 * M_PI * p_g.root_hz;
  const double kp = p_mass * omega * omega, kd = 2 * p_g.damping_ratio * p_mass * omega;
  const double r2 = p_g.turn_radius_m * p_g.turn_radius_m;
  const double max_force = p_g.max_force_g * p_mass * p_gravity;
  double err_local[3], err[3], w[3], w_target[3];
  for (int k = 0; k < 3; ++k) r_force[k] = kp * (p_target_pos[k] - p_pos[k]) + kd * (p_target_lin_vel[k] - p_lin_vel[k]);
  mju_subQuat(err_local, p_target_quat, p_quat);  // the turn from the body to the target, body frame
  mju_rotVecQuat(err, err_local, p_quat);
  mju_rotVecQuat(w, p_w_local, p_quat);
  mju_rotVecQuat(w_target, p_target_w_local, p_target_quat);
  for (int k = 0; k < 3; ++k) r_torque[k] = r2 * (kp * err[k] + kd * (w_target[k] - w[k]));
  const auto cap = [](double* p_vec, double p_max) {
    const double n = mju_norm3(p_vec);
    if (n > p_max) mju_scl3(p_vec, p_vec, p_max / n);
  };
  cap(r_force, max_force);
  cap(r_torque, max_force * p_g.turn_radius_m);
}

GloveTouch glove_touch(const double* p_glove, const double* p_glove_before, double p_glove_radius, const double* p_target,
                       const double* p_target_before, const double* p_axis, double p_target_radius, double p_half_length,
                       double p_dt_s, double p_margin_m) {
  // The point of the target's axis segment nearest the glove's centre.
  double along = 0;
  for (int k = 0; k < 3; ++k) along += (p_glove[k] - p_target[k]) * p_axis[k];
  along = std::clamp(along, -p_half_length, p_half_length);
  double gap[3], gap_len2 = 0;
  for (int k = 0; k < 3; ++k) {
    gap[k] = (p_target[k] + along * p_axis[k]) - p_glove[k];
    gap_len2 += gap[k] * gap[k];
  }
  const double gap_len = std::sqrt(gap_len2);
  GloveTouch out;
  out.touching = gap_len - p_glove_radius - p_target_radius < p_margin_m;
  // Closing speed: the glove's velocity relative to the target's centre, along the gap.
  double closing = 0;
  for (int k = 0; k < 3; ++k) {
    const double v_glove = (p_glove[k] - p_glove_before[k]) / p_dt_s;
    const double v_target = (p_target[k] - p_target_before[k]) / p_dt_s;
    closing += (v_glove - v_target) * gap[k];
  }
  out.closing_mps = closing / std::max(gap_len, 1e-6);
  return out;
}

}  // namespace aip
