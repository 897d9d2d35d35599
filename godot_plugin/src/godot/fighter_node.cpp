#include "fighter_node.h"

#include <algorithm>
#include <cmath>

#include "arena_node.h"
#include "convert.h"
#include "core/policy.h"
#include "core/puppet.h"
#include "core/tracker.h"

namespace aip {

using gdx::Variant;

void AIPFighter::bind() {
  using F = AIPFighter;
  const char* c = kClassName;
  gdx::bind_method<&F::set_fighter>(c, "set_fighter", {"name"});
  gdx::bind_method<&F::get_fighter>(c, "get_fighter");
  gdx::bind_method<&F::set_control_mode>(c, "set_control_mode", {"mode"});
  gdx::bind_method<&F::get_control_mode>(c, "get_control_mode");
  gdx::bind_method<&F::set_policy_path>(c, "set_policy_path", {"path"});
  gdx::bind_method<&F::get_policy_path>(c, "get_policy_path");
  gdx::bind_method<&F::set_puppet_clips_path>(c, "set_puppet_clips_path", {"path"});
  gdx::bind_method<&F::get_puppet_clips_path>(c, "get_puppet_clips_path");
  gdx::bind_method<&F::set_tracker_path>(c, "set_tracker_path", {"path"});
  gdx::bind_method<&F::get_tracker_path>(c, "get_tracker_path");
  gdx::bind_method<&F::set_puppet_drive>(c, "set_puppet_drive", {"drive"});
  gdx::bind_method<&F::get_puppet_drive>(c, "get_puppet_drive");
  gdx::bind_method<&F::set_balance_assist>(c, "set_balance_assist", {"strength"});
  gdx::bind_method<&F::get_balance_assist>(c, "get_balance_assist");
  gdx::bind_method<&F::set_team_color>(c, "set_team_color", {"color"});
  gdx::bind_method<&F::get_team_color>(c, "get_team_color");
  gdx::bind_method<&F::command>(c, "command", {"move"});
  gdx::bind_method<&F::set_turn_rate>(c, "set_turn_rate", {"radians_per_second"});
  gdx::bind_method<&F::get_current_command>(c, "get_current_command");
  gdx::bind_method<&F::get_commands>(c, "get_commands");
  gdx::bind_method<&F::get_active_mode>(c, "get_active_mode");
  gdx::bind_method<&F::is_fallen>(c, "is_fallen");
  gdx::bind_method<&F::get_root_position>(c, "get_root_position");
  gdx::bind_method<&F::get_heading>(c, "get_heading");
  gdx::bind_method<&F::get_last_error>(c, "get_last_error");
  gdx::bind_method<&F::get_policy_metadata>(c, "get_policy_metadata");
  gdx::bind_method<&F::get_policy_usec>(c, "get_policy_usec");
  gdx::bind_method<&F::get_index>(c, "get_index");

  gdx::bind_property(c, "fighter", GDEXTENSION_VARIANT_TYPE_STRING, "set_fighter", "get_fighter");
  gdx::bind_property(c, "control_mode", GDEXTENSION_VARIANT_TYPE_INT, "set_control_mode", "get_control_mode",
                     gdx::kHintEnum, "passive,policy,puppet");
  gdx::bind_property(c, "policy_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_policy_path", "get_policy_path",
                     gdx::kHintFile, "*.onnx");
  gdx::bind_property(c, "puppet_clips_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_puppet_clips_path",
                     "get_puppet_clips_path", gdx::kHintFile, "*.txt");
  gdx::bind_property(c, "tracker_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_tracker_path", "get_tracker_path",
                     gdx::kHintFile, "*.onnx");
  gdx::bind_property(c, "puppet_drive", GDEXTENSION_VARIANT_TYPE_INT, "set_puppet_drive", "get_puppet_drive",
                     gdx::kHintEnum, "kinematic,physical,tracked");
  gdx::bind_property(c, "balance_assist", GDEXTENSION_VARIANT_TYPE_FLOAT, "set_balance_assist", "get_balance_assist",
                     gdx::kHintRange, "0,1,0.05");
  gdx::bind_property(c, "team_color", GDEXTENSION_VARIANT_TYPE_COLOR, "set_team_color", "get_team_color");

  gdx::bind_signal(c, "mode_changed", {{"mode", GDEXTENSION_VARIANT_TYPE_INT}});
  gdx::bind_virtual<&F::_ready>("_ready");
}

AIPArena* AIPFighter::arena() const { return gdx::instance_of<AIPArena>(arena_object_); }

void AIPFighter::refuse(const std::string& p_message) {
  // The first refusal is the cause; later ones (e.g. "stays passive") are its consequence.
  last_error_ = last_error_.empty() ? p_message : last_error_ + "; " + p_message;
  GDX_ERROR("AIPFighter '" + fighter_ + "': " + p_message);
}

void AIPFighter::set_fighter(const std::string& p_name) {
  fighter_ = p_name;
  if (AIPArena* a = arena()) a->attach_fighters();
}

void AIPFighter::set_control_mode(int64_t p_mode) {
  mode_ = (p_mode < 0 || p_mode > 2) ? 0 : p_mode;
  apply();
}

void AIPFighter::set_policy_path(const std::string& p_path) {
  policy_path_ = p_path;
  apply();
}

void AIPFighter::set_puppet_clips_path(const std::string& p_path) {
  puppet_clips_path_ = p_path;
  apply();
}

void AIPFighter::set_tracker_path(const std::string& p_path) {
  tracker_path_ = p_path;
  apply();
}

void AIPFighter::set_puppet_drive(int64_t p_drive) {
  drive_ = (p_drive < 0 || p_drive > 2) ? 1 : p_drive;
  AIPArena* a = arena();
  std::string error;
  if (a && a->core() && index_ >= 0 && !a->core()->set_puppet_drive(index_, PuppetDrive(drive_), &error)) refuse(error);
}

void AIPFighter::set_balance_assist(double p_strength) {
  assist_ = std::clamp(p_strength, 0.0, 1.0);
  AIPArena* a = arena();
  if (a && a->core() && index_ >= 0) a->core()->set_balance_assist(index_, BalanceAssist{assist_});
}

void AIPFighter::_ready() {
  // The arena attaches its fighters when its model loads; a fighter added later asks for it.
  if (arena()) return;
  if (AIPArena* a = gdx::instance_of<AIPArena>(gdx::node_get_parent(owner())))
    if (a->is_loaded()) a->attach_fighters();
}

void AIPFighter::attach(AIPArena* p_arena, int p_index) {
  arena_object_ = p_arena ? p_arena->owner() : nullptr;
  index_ = p_index;
  apply();
}

void AIPFighter::apply() {
  AIPArena* a = arena();
  Arena* core = a ? a->core() : nullptr;
  if (!core || index_ < 0) return;
  last_error_.clear();
  std::string error;

  // Policy: refused models leave the fighter without one (and so passive in policy mode).
  std::unique_ptr<Policy> policy;
  if (!policy_path_.empty()) {
    policy = Policy::load(gdx::globalize_path(policy_path_), core->contract(), &error);
    if (!policy) refuse(error);
  }
  core->set_policy(index_, std::move(policy));

  std::unique_ptr<Puppet> puppet;
  if (!puppet_clips_path_.empty()) {
    auto clips = load_puppet_clips(gdx::globalize_path(puppet_clips_path_), &error);
    if (!clips) {
      refuse(error);
    } else {
      puppet = std::make_unique<Puppet>(std::move(*clips), int(core->layout(index_).qpos_index.size()));
      if (puppet->commands().empty()) {
        refuse("puppet clips '" + puppet_clips_path_ + "' hold no clip for this boxer's " +
               std::to_string(core->layout(index_).qpos_index.size()) + " qpos values");
        puppet.reset();
      }
    }
  }
  core->set_puppet(index_, std::move(puppet));

  // Tracker: a refused one leaves the tracked drive without one (and so physical).
  std::unique_ptr<Tracker> tracker;
  if (!tracker_path_.empty()) {
    tracker = Tracker::load(gdx::globalize_path(tracker_path_), core->contract(), &error);
    if (!tracker) refuse(error);
  }
  core->set_puppet_drive(index_, PuppetDrive::kPhysical);  // so that replacing the tracker is no loss to report
  core->set_tracker(index_, std::move(tracker));
  if (!core->set_puppet_drive(index_, PuppetDrive(drive_), &error)) refuse(error);
  core->set_balance_assist(index_, BalanceAssist{assist_});

  if (!core->set_mode(index_, ControlMode(mode_), &error)) refuse(error);
  Variant mode(int64_t(core->mode(index_)));
  gdx::emit_signal(owner(), gdx::StringName("mode_changed"), &mode, 1);
}

bool AIPFighter::command(const std::string& p_move) {
  AIPArena* a = arena();
  Puppet* p = (a && a->core() && index_ >= 0) ? a->core()->puppet(index_) : nullptr;
  if (!p) {
    GDX_WARN_ONCE("AIPFighter.command: this fighter has no puppet clips (set puppet_clips_path)");
    return false;
  }
  std::string error;
  if (!p->command(p_move, &error)) {
    GDX_WARN_ONCE("AIPFighter.command: " + error);
    last_error_ = error;
    return false;
  }
  return true;
}

void AIPFighter::set_turn_rate(double p_radians_per_s) {
  AIPArena* a = arena();
  if (Puppet* p = (a && a->core() && index_ >= 0) ? a->core()->puppet(index_) : nullptr) p->turn_rate = p_radians_per_s;
}

std::string AIPFighter::get_current_command() const {
  AIPArena* a = arena();
  Puppet* p = (a && a->core() && index_ >= 0) ? a->core()->puppet(index_) : nullptr;
  return p ? p->current_command() : "";
}

gdx::Array AIPFighter::get_commands() const {
  gdx::Array out;
  AIPArena* a = arena();
  if (Puppet* p = (a && a->core() && index_ >= 0) ? a->core()->puppet(index_) : nullptr)
    for (const std::string& c : p->commands()) out.push_back(Variant(c));
  return out;
}

int64_t AIPFighter::get_active_mode() const {
  AIPArena* a = arena();
  return (a && a->core() && index_ >= 0) ? int64_t(a->core()->mode(index_)) : 0;
}

bool AIPFighter::is_fallen() const {
  AIPArena* a = arena();
  return a && a->core() && index_ >= 0 && a->core()->fallen(index_);
}

gdx::Vector3 AIPFighter::get_root_position() const {
  AIPArena* a = arena();
  if (!a || !a->core() || index_ < 0) return {};
  const auto& q = a->core()->layout(index_).qpos_index;
  const double* qpos = a->core()->world().data()->qpos;
  const double p[3] = {qpos[q[0]], qpos[q[1]], qpos[q[2]]};
  return convert::position_to_godot(p);
}

double AIPFighter::get_heading() const {
  AIPArena* a = arena();
  if (!a || !a->core() || index_ < 0) return 0.0;
  const auto& q = a->core()->layout(index_).qpos_index;
  const double* qpos = a->core()->world().data()->qpos;
  const double w = qpos[q[3]], x = qpos[q[4]], y = qpos[q[5]], z = qpos[q[6]];
  // Yaw about MuJoCo's +z is yaw about Godot's +y (convert.h maps z-up to y-up by a rotation).
  return std::atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z));
}

void AIPFighter::follow_root() {
  // Upright frame at the pelvis, turned to the boxer's heading (cameras attached do not wobble).
  const double yaw = get_heading();
  gdx::Transform3D t;
  const float c = float(std::cos(yaw)), s = float(std::sin(yaw));
  t.basis.rows[0][0] = c;
  t.basis.rows[0][2] = s;
  t.basis.rows[2][0] = -s;
  t.basis.rows[2][2] = c;
  t.origin = get_root_position();
  gdx::node3d_set_transform(owner(), t);
}

gdx::Dictionary AIPFighter::get_policy_metadata() const {
  gdx::Dictionary out;
  AIPArena* a = arena();
  const Policy* p = (a && a->core() && index_ >= 0) ? a->core()->policy(index_) : nullptr;
  if (p)
    for (const auto& [k, v] : p->metadata()) out.set(Variant(k), Variant(v));
  return out;
}

double AIPFighter::get_policy_usec() const {
  AIPArena* a = arena();
  const Policy* p = (a && a->core() && index_ >= 0) ? a->core()->policy(index_) : nullptr;
  return p ? p->last_run_usec() : 0.0;
}

}  // namespace aip
