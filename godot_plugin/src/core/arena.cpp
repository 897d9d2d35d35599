#include "arena.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <set>

#include "command_player.h"
#include "commander.h"
#include "policy.h"
#include "puppet.h"
#include "sha256.h"
#include "tracker.h"

namespace aip {

const char* control_mode_name(ControlMode p_mode) {
  switch (p_mode) {
    case ControlMode::kPassive: return "passive";
    case ControlMode::kPolicy: return "policy";
    case ControlMode::kPuppet: return "puppet";
    case ControlMode::kCommanded: return "commanded";
  }
  return "?";
}

const char* puppet_drive_name(PuppetDrive p_drive) {
  switch (p_drive) {
    case PuppetDrive::kKinematic: return "kinematic";
    case PuppetDrive::kPhysical: return "physical";
    case PuppetDrive::kTracked: return "tracked";
  }
  return "?";
}

Arena::~Arena() = default;

std::unique_ptr<Arena> Arena::load_file(const std::string& p_path, std::string* r_error) {
  std::ifstream in(p_path, std::ios::binary);
  if (!in) {
    if (r_error) *r_error = "cannot load MJCF '" + p_path + "': file not found or not readable";
    return nullptr;
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return load_buffer(p_path, bytes, r_error);
}

std::unique_ptr<Arena> Arena::load_buffer(const std::string& p_name, const std::string& p_bytes, std::string* r_error) {
  std::unique_ptr<World> world = World::load_buffer(p_name, p_bytes, r_error);
  if (!world) return nullptr;
  return from_world(std::move(world), p_bytes, r_error);
}

std::unique_ptr<Arena> Arena::load_string(const std::string& p_xml, std::string* r_error) {
  std::unique_ptr<World> world = World::load_string(p_xml, r_error);
  if (!world) return nullptr;
  return from_world(std::move(world), p_xml, r_error);
}

std::unique_ptr<Arena> Arena::from_world(std::unique_ptr<World> p_world, const std::string& p_bytes, std::string* r_error) {
  std::unique_ptr<Arena> arena(new Arena());
  arena->world_ = std::move(p_world);
  arena->sha256_ = sha256_hex(p_bytes);
  if (!arena->build_layouts(r_error)) return nullptr;
  arena->reset_bout();
  arena->bouts_ = 0;
  return arena;
}

// Custom text field of the model, or "" when absent.
static std::string custom_text(const mjModel* p_m, const char* p_name) {
  const int id = mj_name2id(p_m, mjOBJ_TEXT, p_name);
  return id < 0 ? std::string() : std::string(p_m->text_data + p_m->text_adr[id]);
}

bool Arena::build_layouts(std::string* r_error) {
  const mjModel* m = world_->model();
  auto fail = [&](const std::string& p_why) {
    if (r_error) *r_error = "not an AIP arena model: " + p_why;
    return false;
  };
  const std::vector<std::string> fighters = split_words(custom_text(m, "aip:fighters"));
  bodies_ = split_words(custom_text(m, "aip:bodies"));
  joints_ = split_words(custom_text(m, "aip:joints"));
  actuators_ = split_words(custom_text(m, "aip:actuators"));
  if (fighters.empty()) {
    // A plain MuJoCo world (no boxers): it steps and renders, but has no fighters to drive.
    touching_.assign(size_t(m->ngeom), std::vector<bool>(size_t(m->nbody), false));
    stand_key_ = m->nkey > 0 ? 0 : -1;
    return true;
  }
  if (bodies_.empty() || joints_.empty() || actuators_.empty())
    return fail("custom text aip:fighters is set but aip:bodies, aip:joints or aip:actuators is missing "
                "(the arena written by python -m aip.character has them all)");
  const std::vector<std::string> feet = split_words(custom_text(m, "aip:foot_bodies"));
  const std::vector<std::string> gloves = split_words(custom_text(m, "aip:glove_geoms"));
  std::vector<std::string> targets = split_words(custom_text(m, "aip:torso_bodies"));
  for (const std::string& h : split_words(custom_text(m, "aip:head_body"))) targets.push_back(h);
  const std::string stand = custom_text(m, "aip:stand_key");
  stand_key_ = stand.empty() ? (m->nkey > 0 ? 0 : -1) : mj_name2id(m, mjOBJ_KEY, split_words(stand)[0].c_str());
  floor_geom_ = mj_name2id(m, mjOBJ_GEOM, "floor");

  auto id_of = [&](int p_type, const std::string& p_name, int* r_id) {
    *r_id = mj_name2id(m, p_type, p_name.c_str());
    return *r_id >= 0;
  };
  fighters_.clear();
  for (const std::string& f : fighters) {
    Fighter fighter;
    FighterLayout& L = fighter.layout;
    L.name = f;
    int root = -1;
    if (!id_of(mjOBJ_BODY, f + "/" + bodies_[0], &root)) return fail("no body " + f + "/" + bodies_[0]);
    const int free = m->body_jntadr[root];
    if (m->body_jntnum[root] < 1 || m->jnt_type[free] != mjJNT_FREE)
      return fail("body " + f + "/" + bodies_[0] + " must carry a free joint first");
    for (int k = 0; k < 7; ++k) L.qpos_index.push_back(m->jnt_qposadr[free] + k);
    for (int k = 0; k < 6; ++k) L.qvel_index.push_back(m->jnt_dofadr[free] + k);
    for (const std::string& j : joints_) {
      int id;
      if (!id_of(mjOBJ_JOINT, f + "/" + j, &id)) return fail("no joint " + f + "/" + j);
      L.qpos_index.push_back(m->jnt_qposadr[id]);
      L.qvel_index.push_back(m->jnt_dofadr[id]);
      const bool limited = m->jnt_limited[id] != 0;
      L.hinges.push_back({j, limited ? m->jnt_range[2 * id] : -INFINITY, limited ? m->jnt_range[2 * id + 1] : INFINITY});
    }
    std::set<int> foot_ids, target_ids;
    for (const std::string& b : bodies_) {
      int id;
      if (!id_of(mjOBJ_BODY, f + "/" + b, &id)) return fail("no body " + f + "/" + b);
      L.body_ids.push_back(id);
      if (std::find(feet.begin(), feet.end(), b) != feet.end()) {
        foot_ids.insert(id);
        L.foot_body_ids.push_back(id);
      }
      if (std::find(targets.begin(), targets.end(), b) != targets.end()) L.target_body_ids.push_back(id);
    }
    for (const std::string& a : actuators_) {
      int id;
      if (!id_of(mjOBJ_ACTUATOR, f + "/" + a, &id)) return fail("no actuator " + f + "/" + a);
      L.actuator_ids.push_back(id);
      L.ctrl_low.push_back(m->actuator_ctrlrange[2 * id]);
      L.ctrl_high.push_back(m->actuator_ctrlrange[2 * id + 1]);
    }
    for (int g = 0; g < m->ngeom; ++g) {
      const int b = m->geom_bodyid[g];
      if (std::find(L.body_ids.begin(), L.body_ids.end(), b) != L.body_ids.end() && !foot_ids.count(b))
        L.fall_geom_ids.push_back(g);
    }
    for (const std::string& g : gloves) {
      int id;
      if (id_of(mjOBJ_GEOM, f + "/" + g, &id)) L.glove_geom_ids.push_back(id);
    }
    for (int g = 0; g < m->ngeom; ++g)
      if (std::find(L.target_body_ids.begin(), L.target_body_ids.end(), m->geom_bodyid[g]) != L.target_body_ids.end())
        L.target_geom_ids.push_back(g);
    for (int b = 1; b < m->nbody; ++b)
      if (m->body_rootid[b] == root) fighter.subtree_bodies.push_back(b);
    fighter.mass = m->body_subtreemass[root];
    fighter.passive_ctrl.assign(L.actuator_ids.size(), 0.0);
    if (stand_key_ >= 0)
      for (size_t i = 0; i < L.actuator_ids.size(); ++i)
        fighter.passive_ctrl[i] = m->key_ctrl[stand_key_ * m->nu + L.actuator_ids[i]];
    fighters_.push_back(std::move(fighter));
  }
  touching_.assign(size_t(m->ngeom), std::vector<bool>(size_t(m->nbody), false));
  hit_geom_xpos_.assign(size_t(3 * m->ngeom), 0.0);
  return true;
}

PolicyContract Arena::contract() const {
  PolicyContract c;
  c.arena_sha256 = sha256_;
  c.bodies = bodies_;
  c.joints = joints_;
  c.actuators = actuators_;
  c.timestep_s = world_->timestep();
  if (!fighters_.empty()) {
    c.nq = int(fighters_[0].layout.qpos_index.size());
    c.nv = int(fighters_[0].layout.qvel_index.size());
    c.nbody = int(fighters_[0].layout.body_ids.size());
    c.nu = int(fighters_[0].layout.actuator_ids.size());
  }
  return c;
}

int Arena::fighter_index(const std::string& p_name) const {
  for (int i = 0; i < fighter_count(); ++i)
    if (fighters_[size_t(i)].layout.name == p_name) return i;
  return -1;
}

void Arena::set_policy(int p_fighter, std::unique_ptr<Policy> p_policy) {
  if (p_policy) decimation_ = p_policy->decimation();
  fighters_[size_t(p_fighter)].policy = std::move(p_policy);
}

void Arena::set_puppet(int p_fighter, std::unique_ptr<Puppet> p_puppet) {
  Fighter& f = fighters_[size_t(p_fighter)];
  f.puppet = std::move(p_puppet);
  if (f.puppet) {
    std::vector<double> q;
    for (int i : f.layout.qpos_index) q.push_back(world_->data()->qpos[i]);
    f.puppet->reset(q.data());
  }
}

void Arena::set_tracker(int p_fighter, std::unique_ptr<Tracker> p_tracker) {
  Fighter& f = fighters_[size_t(p_fighter)];
  if (p_tracker) decimation_ = p_tracker->decimation();
  f.tracker = std::move(p_tracker);
  if (!f.tracker && f.mode == ControlMode::kCommanded) {
    f.mode = ControlMode::kPassive;
    f.error = "fighter '" + f.layout.name + "' lost its tracker: the commanded fighter is passive now";
  }
  if (!f.tracker && f.drive == PuppetDrive::kTracked) {
    f.drive = PuppetDrive::kPhysical;
    f.error = "fighter '" + f.layout.name + "' lost its tracker: its puppet drive is physical now";
  }
}

void Arena::set_commander(int p_fighter, std::unique_ptr<Commander> p_commander) {
  Fighter& f = fighters_[size_t(p_fighter)];
  if (p_commander) decimation_ = p_commander->decimation();
  f.commander = std::move(p_commander);
  f.last_action = -1;
  f.decision_count = 0;
  if (!f.commander && f.mode == ControlMode::kCommanded) {
    f.mode = ControlMode::kPassive;
    f.error = "fighter '" + f.layout.name + "' lost its commander: it is passive now";
  }
}

bool Arena::follows_by_tracker(const Fighter& p_f) {
  return p_f.mode == ControlMode::kCommanded || (p_f.mode == ControlMode::kPuppet && p_f.drive == PuppetDrive::kTracked);
}

bool Arena::set_puppet_drive(int p_fighter, PuppetDrive p_drive, std::string* r_error) {
  Fighter& f = fighters_[size_t(p_fighter)];
  clear_applied_forces(f);  // a physical puppet's forces end with the drive
  if (p_drive == PuppetDrive::kTracked && !f.tracker) {
    if (r_error) *r_error = "fighter '" + f.layout.name + "' has no tracker: its puppet drive stays physical";
    f.drive = PuppetDrive::kPhysical;
    return false;
  }
  f.drive = p_drive;
  return true;
}

void Arena::set_balance_assist(int p_fighter, const BalanceAssist& p_assist) {
  Fighter& f = fighters_[size_t(p_fighter)];
  f.assist = p_assist;
  f.assist.strength = std::clamp(p_assist.strength, 0.0, 1.0);
  f.assist.damping_ratio = std::max(0.0, p_assist.damping_ratio);
  if (f.mode != ControlMode::kPuppet) clear_applied_forces(f);
}

void Arena::clear_applied_forces(const Fighter& p_fighter) {
  mjData* d = world_->data();
  for (int b : p_fighter.subtree_bodies) std::fill(d->xfrc_applied + 6 * b, d->xfrc_applied + 6 * b + 6, 0.0);
}

bool Arena::set_mode(int p_fighter, ControlMode p_mode, std::string* r_error) {
  Fighter& f = fighters_[size_t(p_fighter)];
  clear_applied_forces(f);  // a physical puppet's forces end with the puppet
  if ((p_mode == ControlMode::kPolicy && !f.policy) || (p_mode == ControlMode::kPuppet && !f.puppet)) {
    if (r_error)
      *r_error = "fighter '" + f.layout.name + "' has no " + (p_mode == ControlMode::kPolicy ? "policy" : "puppet clips") +
                 ": it stays passive";
    f.mode = ControlMode::kPassive;
    return false;
  }
  if (p_mode == ControlMode::kCommanded) {
    // the commander picks clips, the puppet plays them, the tracker moves the body along them
    std::string missing;
    if (!f.commander) missing = "no commander";
    else if (!f.puppet) missing = "no puppet clips";
    else if (!f.tracker) missing = "no tracker";
    if (missing.empty()) {
      const std::vector<std::string> known = f.puppet->commands();
      for (const std::string& c : f.commander->commands())
        if (std::find(known.begin(), known.end(), c) == known.end())
          missing += (missing.empty() ? "puppet clips without the commander's command" : ",") + std::string(" ") + c;
    }
    if (!missing.empty()) {
      if (r_error) *r_error = "fighter '" + f.layout.name + "' is commanded with " + missing + ": it stays passive";
      f.mode = ControlMode::kPassive;
      return false;
    }
    f.last_action = -1;
  }
  f.mode = p_mode;
  return true;
}

void Arena::gather(int p_fighter, RawState* r_state) const {
  const FighterLayout& L = fighters_[size_t(p_fighter)].layout;
  const mjData* d = world_->data();
  r_state->qpos.resize(L.qpos_index.size());
  r_state->qvel.resize(L.qvel_index.size());
  r_state->xpos.resize(3 * L.body_ids.size());
  for (size_t i = 0; i < L.qpos_index.size(); ++i) r_state->qpos[i] = float(d->qpos[L.qpos_index[i]]);
  for (size_t i = 0; i < L.qvel_index.size(); ++i) r_state->qvel[i] = float(d->qvel[L.qvel_index[i]]);
  for (size_t b = 0; b < L.body_ids.size(); ++b)
    for (int k = 0; k < 3; ++k) r_state->xpos[3 * b + k] = float(d->xpos[3 * L.body_ids[b] + k]);
}

std::string Arena::take_fighter_error(int p_fighter) {
  std::string out;
  out.swap(fighters_[size_t(p_fighter)].error);
  return out;
}

void Arena::run_controllers(TickStats* r_stats) {
  mjData* d = world_->data();
  RawState self, opponent;
  std::vector<double> ctrl;
  for (int f = 0; f < fighter_count(); ++f) {
    Fighter& F = fighters_[size_t(f)];
    if (F.mode == ControlMode::kPolicy) {
      gather(f, &self);
      gather((f + 1) % fighter_count(), &opponent);
      std::string error;
      if (!F.policy->act(self, opponent, &ctrl, &error)) {
        F.mode = ControlMode::kPassive;  // the bout goes on; the caller learns why from the error
        F.error = error + "; the fighter is passive now";
        ctrl = F.passive_ctrl;
      } else {
        r_stats->policy_usec += F.policy->last_run_usec();
        r_stats->policy_steps += 1;
      }
    } else if (follows_by_tracker(F)) {
      std::string error;
      const bool commanded = F.mode == ControlMode::kCommanded;
      bool decided = false;
      if (commanded && !command_fighter(f, &decided, &error)) {
        F.mode = ControlMode::kPassive;
        F.error = error + "; the fighter is passive now";
        ctrl = F.passive_ctrl;
      } else if (!track_puppet(f, &ctrl, &error)) {
        F.mode = ControlMode::kPassive;
        F.error = error + "; the fighter is passive now";
        ctrl = F.passive_ctrl;
      } else {
        r_stats->policy_usec += F.tracker->last_run_usec();
        r_stats->policy_steps += 1;
        if (decided) {
          r_stats->policy_usec += F.commander->last_run_usec();
          r_stats->policy_steps += 1;
        }
      }
    } else if (F.mode == ControlMode::kPuppet) {
      // The actuators hold the puppet's own pose so they do not fight the written state.
      ctrl.assign(F.layout.actuator_ids.size(), 0.0);
      for (size_t i = 0; i < ctrl.size() && 7 + i < F.layout.qpos_index.size(); ++i)
        ctrl[i] = std::clamp(d->qpos[F.layout.qpos_index[7 + i]], F.layout.ctrl_low[i], F.layout.ctrl_high[i]);
    } else {
      ctrl = F.passive_ctrl;
    }
    for (size_t i = 0; i < F.layout.actuator_ids.size(); ++i) d->ctrl[F.layout.actuator_ids[i]] = ctrl[i];
  }
}

bool Arena::decides(const Fighter& p_fighter) const {
  // Every decision_steps policy steps of the bout (the trainer's episode clock); a commander that
  // commits to its moves lets a punch, step or dodge play to its end first.
  if ((steps_ / decimation_) % p_fighter.commander->decision_steps() != 0) return false;
  return !(p_fighter.commander->commit_moves() && p_fighter.puppet->moving());
}

bool Arena::command_fighter(int p_fighter, bool* r_decided, std::string* r_error) {
  Fighter& F = fighters_[size_t(p_fighter)];
  const int opponent = (p_fighter + 1) % fighter_count();
  if (!F.commander || !F.puppet) {
    if (r_error) *r_error = "fighter '" + F.layout.name + "' is commanded without a commander or puppet clips";
    return false;
  }
  *r_decided = decides(F);
  if (*r_decided) {
    RawState self, opp;
    gather(p_fighter, &self);
    gather(opponent, &opp);
    const int action = F.commander->decide(self, opp, r_error);
    if (action < 0) return false;
    F.last_action = action;
    ++F.decision_count;
    if (action != Commander::kKeep && !F.puppet->command(F.commander->command_of(action), r_error)) return false;
  }
  face(*F.puppet, world_->data()->qpos + fighters_[size_t(opponent)].layout.qpos_index[0]);
  return true;
}

bool Arena::track_puppet(int p_fighter, std::vector<double>* r_ctrl, std::string* r_error) {
  Fighter& F = fighters_[size_t(p_fighter)];
  if (!F.tracker || !F.puppet) {
    if (r_error) *r_error = "fighter '" + F.layout.name + "' is tracked without a tracker or puppet clips";
    return false;
  }
  // The reference k policy steps ahead (steps of the tracker's own rate, as it was trained), from
  // the clip player run ahead in physics steps as the arena will run it.
  const std::vector<int>& offsets = F.tracker->ref_offsets();
  const double dt = world_->timestep();
  std::vector<double> ahead_s(offsets.size());
  for (size_t i = 0; i < offsets.size(); ++i) ahead_s[i] = offsets[i] * F.tracker->decimation() * dt;
  std::vector<double> frames(offsets.size() * F.layout.qpos_index.size());
  F.puppet->peek_frames(ahead_s, dt, frames.data());
  RawState self;
  gather(p_fighter, &self);
  return F.tracker->act(self, frames, r_ctrl, r_error);
}

void Arena::puppet_root_wrench(int p_fighter, const double* p_qpos, const double* p_qvel, double* r_force,
                               double* r_torque) const {
  const Fighter& F = fighters_[size_t(p_fighter)];
  const FighterLayout& L = F.layout;
  const mjData* d = world_->data();
  double x[3], v[3], quat[4], w_local[3];
  for (int k = 0; k < 3; ++k) x[k] = d->qpos[L.qpos_index[size_t(k)]];
  for (int k = 0; k < 4; ++k) quat[k] = d->qpos[L.qpos_index[size_t(3 + k)]];
  for (int k = 0; k < 3; ++k) v[k] = d->qvel[L.qvel_index[size_t(k)]];
  for (int k = 0; k < 3; ++k) w_local[k] = d->qvel[L.qvel_index[size_t(3 + k)]];
  aip::puppet_root_wrench(puppet_gains, F.mass, std::fabs(world_->model()->opt.gravity[2]), x, quat, v, w_local, p_qpos,
                          p_qpos + 3, p_qvel, p_qvel + 3, r_force, r_torque);
}

void Arena::drive_puppet(Fighter& p_f, const double* p_qpos, const double* p_qvel) {
  const mjModel* m = world_->model();
  mjData* d = world_->data();
  const FighterLayout& L = p_f.layout;
  // Joints: the actuators hold the clip's angles.
  for (size_t i = 0; i < L.actuator_ids.size() && 7 + i < L.qpos_index.size(); ++i)
    d->ctrl[L.actuator_ids[i]] = std::clamp(p_qpos[7 + i], L.ctrl_low[i], L.ctrl_high[i]);
  // Gravity cancelled body by body (xfrc_applied acts at each body's centre of mass).
  for (int b : p_f.subtree_bodies) {
    double* f = d->xfrc_applied + 6 * b;
    std::fill(f, f + 6, 0.0);
    for (int k = 0; k < 3; ++k) f[k] = -m->body_mass[b] * m->opt.gravity[k];
  }
  // Root: a bounded spring-damper toward the clip's root position and orientation.
  double force[3], torque[3];
  puppet_root_wrench(int(&p_f - fighters_.data()), p_qpos, p_qvel, force, torque);
  double* root = d->xfrc_applied + 6 * L.body_ids[0];
  for (int k = 0; k < 3; ++k) root[k] += force[k];
  for (int k = 0; k < 3; ++k) root[3 + k] += torque[k];
  // A clip held back (the opponent stands in the way) waits for the body instead of walking
  // on through the opponent and pulling ever harder.
  const double xy[2] = {d->qpos[L.qpos_index[0]], d->qpos[L.qpos_index[1]]};
  p_f.puppet->hold_within(xy, puppet_gains.max_lag_m);
}

void Arena::balance_assist_torque(int p_fighter, double* r_torque) const {
  const Fighter& F = fighters_[size_t(p_fighter)];
  const FighterLayout& L = F.layout;
  const mjModel* m = world_->model();
  const mjData* d = world_->data();
  r_torque[0] = r_torque[1] = r_torque[2] = 0;
  if (F.assist.strength <= 0 || L.foot_body_ids.empty()) return;
  // The midpoint of the feet, and the centre of mass of the current poses (xipos: mj_kinematics).
  double support[3] = {0, 0, 0}, com[3] = {0, 0, 0}, mass = 0;
  for (int b : L.foot_body_ids)
    for (int k = 0; k < 3; ++k) support[k] += d->xpos[3 * b + k] / double(L.foot_body_ids.size());
  for (int b : F.subtree_bodies) {
    mass += m->body_mass[b];
    for (int k = 0; k < 3; ++k) com[k] += m->body_mass[b] * d->xipos[3 * b + k];
  }
  for (int k = 0; k < 3; ++k) com[k] /= mass;
  double quat[4], w_local[3];
  for (int k = 0; k < 4; ++k) quat[k] = d->qpos[L.qpos_index[size_t(3 + k)]];
  for (int k = 0; k < 3; ++k) w_local[k] = d->qvel[L.qvel_index[size_t(3 + k)]];
  balance_torque(F.assist, F.mass, std::fabs(m->opt.gravity[2]), com, support, quat, w_local, r_torque);
}

void Arena::assist_balance(const Fighter& p_f) {
  double* out = world_->data()->xfrc_applied + 6 * p_f.layout.body_ids[0];
  std::fill(out, out + 6, 0.0);
  balance_assist_torque(int(&p_f - fighters_.data()), out + 3);
}

TickStats Arena::tick(int p_substeps, std::string* r_error) {
  TickStats stats;
  hits_.clear();
  const auto t0 = std::chrono::steady_clock::now();
  bool any_puppet = false, any_assist = false;
  for (const Fighter& f : fighters_) {
    any_puppet = any_puppet || f.mode == ControlMode::kPuppet || f.mode == ControlMode::kCommanded;
    any_assist = any_assist || (f.mode != ControlMode::kPuppet && f.mode != ControlMode::kCommanded && f.assist.strength > 0);
  }
  const long tick_substeps = std::lround(rules::kGameTickSubsteps);
  const double dt = world_->timestep();
  std::vector<double> q, v;
  for (int remaining = p_substeps; remaining > 0;) {
    if (steps_ % decimation_ == 0) run_controllers(&stats);
    int chunk = std::min<long>(remaining, decimation_ - steps_ % decimation_);
    if (any_assist) {
      chunk = 1;  // the assist follows the body step by step
      for (const Fighter& f : fighters_)
        if (f.mode != ControlMode::kPuppet && f.mode != ControlMode::kCommanded) assist_balance(f);
    }
    if (any_puppet) {
      chunk = 1;  // puppets write their pose before every physics step
      mjData* d = world_->data();
      for (int i = 0; i < fighter_count(); ++i) {
        Fighter& f = fighters_[size_t(i)];
        if (f.mode != ControlMode::kPuppet && f.mode != ControlMode::kCommanded) continue;
        // A commanded fighter's later game ticks of the policy step turn it (the first one did, with
        // the decision, before the tracker's peek).
        if (f.mode == ControlMode::kCommanded && steps_ % tick_substeps == 0 && steps_ % decimation_ != 0)
          face(*f.puppet, d->qpos + fighters_[size_t((i + 1) % fighter_count())].layout.qpos_index[0]);
        q.resize(f.layout.qpos_index.size());
        v.resize(f.layout.qvel_index.size());
        f.puppet->advance(dt, q.data(), v.data());
        if (follows_by_tracker(f)) {
          // The tracker wrote ctrl at the policy step; the clip only waits for a held-back body.
          const double xy[2] = {d->qpos[f.layout.qpos_index[0]], d->qpos[f.layout.qpos_index[1]]};
          f.puppet->hold_within(xy, puppet_gains.max_lag_m);
          continue;
        }
        if (f.drive == PuppetDrive::kPhysical) {
          drive_puppet(f, q.data(), v.data());
          continue;
        }
        for (size_t i = 0; i < q.size(); ++i) d->qpos[f.layout.qpos_index[i]] = q[i];
        for (size_t i = 0; i < v.size(); ++i) d->qvel[f.layout.qvel_index[i]] = v[i];
      }
    }
    std::string error;
    if (!world_->step(chunk, &error)) {
      // The world reset itself to the stand keyframe: this bout is over.
      stats.diverged = true;
      if (r_error) *r_error = error;
      reset_bout();
      break;
    }
    steps_ += chunk;
    remaining -= chunk;
    if (steps_ % decimation_ == 0) detect_hits(double(steps_ - hit_step_) * dt);
  }
  const double total = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  stats.physics_usec = total - stats.policy_usec;
  return stats;
}

void Arena::reset_bout() {
  const mjModel* m = world_->model();
  mjData* d = world_->data();
  if (stand_key_ >= 0) {
    mj_resetDataKeyframe(m, d, stand_key_);
  } else {
    mj_resetData(m, d);
  }
  mj_forward(m, d);
  steps_ = 0;
  ++bouts_;
  for (auto& row : touching_) std::fill(row.begin(), row.end(), false);
  rebase_hits();
  std::vector<double> q;
  for (Fighter& f : fighters_) {
    if (!f.puppet) continue;
    q.clear();
    for (int i : f.layout.qpos_index) q.push_back(d->qpos[i]);
    f.puppet->reset(q.data());
  }
}

bool Arena::fallen(int p_fighter) const {
  const mjModel* m = world_->model();
  const mjData* d = world_->data();
  for (int g : fighters_[size_t(p_fighter)].layout.fall_geom_ids)
    if (geom_lowest_point(m, d, g) < fall_margin_m) return true;
  return false;
}

void Arena::rebase_hits() {
  const mjData* d = world_->data();
  std::copy(d->geom_xpos, d->geom_xpos + hit_geom_xpos_.size(), hit_geom_xpos_.begin());
  hit_step_ = steps_;
}

const std::vector<HitEvent>& Arena::evaluate_hits(double p_dt_s) {
  hits_.clear();
  detect_hits(p_dt_s);
  return hits_;
}

void Arena::detect_hits(double p_dt_s) {
  const mjModel* m = world_->model();
  const mjData* d = world_->data();
  const double dt = p_dt_s;
  if (!(dt > 0)) return;
  std::vector<std::pair<int, int>> now;  // (glove geom, target body) touching now
  for (int a = 0; a < fighter_count(); ++a) {
    for (int glove : fighters_[size_t(a)].layout.glove_geom_ids) {
      const double* g_now = d->geom_xpos + 3 * glove;
      const double* g_before = hit_geom_xpos_.data() + 3 * glove;
      for (int t = 0; t < fighter_count(); ++t) {
        if (t == a) continue;
        const FighterLayout& T = fighters_[size_t(t)].layout;
        for (int body : T.target_body_ids) {
          // The touch of the glove and this body: its fastest closing over the body's touching geoms.
          bool touching = false;
          double closing = 0;
          for (int tg : T.target_geom_ids) {
            if (m->geom_bodyid[tg] != body) continue;
            const bool capsule = m->geom_type[tg] == mjGEOM_CAPSULE;
            const double radius = capsule || m->geom_type[tg] == mjGEOM_SPHERE ? m->geom_size[3 * tg] : m->geom_rbound[tg];
            const double axis[3] = {d->geom_xmat[9 * tg + 2], d->geom_xmat[9 * tg + 5], d->geom_xmat[9 * tg + 8]};
            const GloveTouch touch = glove_touch(g_now, g_before, m->geom_size[3 * glove], d->geom_xpos + 3 * tg,
                                                 hit_geom_xpos_.data() + 3 * tg, axis, radius,
                                                 capsule ? m->geom_size[3 * tg + 1] : 0.0, dt, rules::kHitTouchMarginM);
            if (!touch.touching) continue;
            closing = touching ? std::max(closing, touch.closing_mps) : touch.closing_mps;
            touching = true;
          }
          if (!touching) continue;
          now.emplace_back(glove, body);
          // A touch scores once, when it begins, if the glove closes fast enough.
          if (!touching_[size_t(glove)][size_t(body)] && closing >= hit_speed_mps)
            hits_.push_back({a, t, glove, body, closing});
        }
      }
    }
  }
  for (auto& row : touching_) std::fill(row.begin(), row.end(), false);
  for (const auto& [g, b] : now) touching_[size_t(g)][size_t(b)] = true;
  rebase_hits();
}

}  // namespace aip
