// The rules the trainer implements too, as plain functions of MuJoCo state: falls, hits, the
// balance assist and the physical puppet drive's root spring. Each has one definition
// (docs/rules.md), one set of constants (trainer/aip/rules.py, read here through the header the
// build generates from it: aip_rules.gen.h) and a parity test against the trainer's
// implementation on shared fixtures (godot_plugin/tests/test_rules_parity.cpp). Plain C++: no
// Godot headers.
#pragma once

#include <mujoco/mujoco.h>

#include "aip_rules.gen.h"

namespace aip {

// --- falls -------------------------------------------------------------------------------------

// Height of the lowest point of geom p_geom, from its shape and pose (sphere, capsule, box,
// cylinder and ellipsoid exactly; other shapes by their bounding radius). A fighter has fallen
// when one of its geoms other than the feet's is below rules::kFallMarginM (Arena::fallen).
double geom_lowest_point(const mjModel* p_model, const mjData* p_data, int p_geom);

// --- balance assist ------------------------------------------------------------------------------

// A game-side help for a fighter on its policy (or passive; never a puppet), off unless asked
// for. While the fighter leans (its centre of mass off the midpoint of its feet) further than
// free_lean_deg, an external torque on its root body cancels a fraction of gravity's toppling
// moment beyond that lean and damps the root's tipping rate. Within free_lean_deg, where the
// policy steps and punches, it does nothing. At strength s below 1 the fighter still falls when
// pushed or thrown far enough. The trainer implements it too (trainer/aip/assist.py) so that a
// policy can be trained with the help it will have, as the demo's spar policy was.
struct BalanceAssist {
  double strength = 0;                                // 0: off; 1: the toppling moment beyond the free lean fully cancelled
  double free_lean_deg = rules::kAssistFreeLeanDeg;   // lean left wholly to the policy
  double damping_ratio = rules::kAssistDampingRatio;  // of the tipping-rate damping, for a pendulum of the fighter's size
};

// World torque (r_torque, 3) on a fighter's root body: p_com its centre of mass, p_support the
// midpoint of its feet, p_quat (wxyz) and p_w_local (body frame, MuJoCo's free joint) its root's
// orientation and angular velocity, p_mass the whole fighter's, p_gravity > 0.
void balance_torque(const BalanceAssist& p_assist, double p_mass, double p_gravity, const double* p_com,
                    const double* p_support, const double* p_quat, const double* p_w_local, double* r_torque);

// --- physical puppet drive -------------------------------------------------------------------

// The physical drive's root spring-damper, in terms of the fighter's own mass M.
struct PuppetDriveGains {
  double root_hz = rules::kPuppetRootHz;              // natural frequency of the root spring (stiffness M (2 pi f)^2)
  double damping_ratio = rules::kPuppetDampingRatio;  // 1: critically damped
  double max_force_g = rules::kPuppetMaxForceG;       // the spring's force is at most this many times M g
  double turn_radius_m = rules::kPuppetTurnRadiusM;   // rotation gains and torque cap are the linear ones times r^2, r
  double max_lag_m = rules::kPuppetMaxLagM;           // a clip farther than this from the body waits for it (kPhysical, kTracked)
};

// World force and torque (r_force, r_torque: 3 each) pulling a root body toward its target:
// position p_pos, orientation p_quat (wxyz), world linear velocity p_lin_vel and body-frame angular
// velocity p_w_local of the body, the same four of the target (the clip's root; its velocities
// as MuJoCo's free joint has them), the whole fighter's mass and p_gravity > 0.
//   force  = cap(kp (x* - x) + kd (v* - v), max_force_g M g)
//   torque = cap(r^2 (kp R(q) log(q^-1 q*) + kd (w*_world - w_world)), max_force_g M g r)
// with kp = M (2 pi root_hz)^2 and kd = 2 damping_ratio M (2 pi root_hz).
void puppet_root_wrench(const PuppetDriveGains& p_gains, double p_mass, double p_gravity, const double* p_pos,
                        const double* p_quat, const double* p_lin_vel, const double* p_w_local, const double* p_target_pos,
                        const double* p_target_quat, const double* p_target_lin_vel, const double* p_target_w_local,
                        double* r_force, double* r_torque);

// --- hits ------------------------------------------------------------------------------------

// A glove (sphere, centre p_glove) against one target geom (a sphere, or a capsule along its axis
// p_axis with half length p_half_length): whether their surfaces are closer than p_margin_m, and
// how fast the glove closes on it along the line from its centre to the nearest point of the
// target's axis segment. Velocities are finite differences over p_dt_s from the poses one
// evaluation before (p_glove_before, p_target_before). Arena::detect_hits applies the rule.
struct GloveTouch {
  bool touching = false;
  double closing_mps = 0;
};
GloveTouch glove_touch(const double* p_glove, const double* p_glove_before, double p_glove_radius, const double* p_target,
                       const double* p_target_before, const double* p_axis, double p_target_radius, double p_half_length,
                       double p_dt_s, double p_margin_m);

}  // namespace aip
