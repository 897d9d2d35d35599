#include "fighter_node.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "arena_node.h"
#include "convert.h"
#include "core/command_player.h"
#include "core/commander.h"
#include "core/policy.h"
#include "core/puppet.h"
#include "core/tracker.h"

namespace aip {

using gdx::Variant;

// A float for a message: "0.6", not "0.600000".
static std::string number(double p_value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", p_value);
  return text;
}

namespace {

// The GDScript names of ControlMode and PuppetDrive, in their order (AIPFighter.CONTROL_POLICY...).
const char* const kControlConstants[] = {"CONTROL_PASSIVE", "CONTROL_POLICY", "CONTROL_PUPPET", "CONTROL_COMMANDED"};
const char* const kDriveConstants[] = {"PUPPET_DRIVE_KINEMATIC", "PUPPET_DRIVE_PHYSICAL", "PUPPET_DRIVE_TRACKED"};
constexpr int64_t kControlCount = 4, kDriveCount = 3;

// "CONTROL_PASSIVE (0), CONTROL_POLICY (1) or CONTROL_PUPPET (2)"
std::string allowed(const char* const* p_names, int64_t p_count) {
  std::string out;
  for (int64_t i = 0; i < p_count; ++i)
    out += std::string(i == 0 ? "" : (i + 1 == p_count ? " or " : ", ")) + p_names[i] + " (" + std::to_string(i) + ")";
  return out;
}

// An exported model (Policy, Tracker, Commander) read through Godot's file API, so that res:// loads from a
// .pck as from a folder; null with r_error otherwise.
template <class T>
std::unique_ptr<T> load_model(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error) {
  std::string bytes;
  if (!gdx::read_file(p_path, &bytes, r_error)) {
    *r_error = "cannot load ONNX model '" + p_path + "': " + *r_error;
    return nullptr;
  }
  return T::load_bytes(p_path, bytes, p_contract, r_error);
}

}  // namespace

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
  gdx::bind_method<&F::set_control>(c, "set_control", {"mode", "policy_path"});
  gdx::bind_method<&F::command>(c, "command", {"move"});
  gdx::bind_method<&F::set_turn_rate>(c, "set_turn_rate", {"radians_per_second"});
  gdx::bind_method<&F::get_current_command>(c, "get_current_command");
  gdx::bind_method<&F::get_commands>(c, "get_commands");
  gdx::bind_method<&F::get_active_mode>(c, "get_active_mode");
  gdx::bind_method<&F::is_fallen>(c, "is_fallen");
  gdx::bind_method<&F::get_root_position>(c, "get_root_position");
  gdx::bind_method<&F::get_heading>(c, "get_heading");
  gdx::bind_method<&F::face_turn_rate>(c, "face_turn_rate", {"target"});
  gdx::bind_method<&F::get_last_error>(c, "get_last_error");
  gdx::bind_method<&F::get_policy_metadata>(c, "get_policy_metadata");
  gdx::bind_method<&F::get_policy_usec>(c, "get_policy_usec");
  gdx::bind_method<&F::get_fighter_index>(c, "get_fighter_index");
  gdx::bind_method<&F::get_configuration_warnings>(c, "get_configuration_warnings");

  static_assert(int64_t(ControlMode::kCommanded) == kControlCount - 1 && int64_t(PuppetDrive::kTracked) == kDriveCount - 1);
  for (int64_t i = 0; i < kControlCount; ++i) gdx::bind_integer_constant(c, "ControlMode", kControlConstants[i], i);
  for (int64_t i = 0; i < kDriveCount; ++i) gdx::bind_integer_constant(c, "PuppetDrive", kDriveConstants[i], i);

  gdx::bind_property(c, "fighter", GDEXTENSION_VARIANT_TYPE_STRING, "set_fighter", "get_fighter");
  gdx::bind_enum_property(c, "control_mode", "set_control_mode", "get_control_mode", "ControlMode", "Passive,Policy,Puppet,Commanded");
  gdx::bind_property(c, "policy_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_policy_path", "get_policy_path",
                     gdx::kHintFile, "*.onnx");
  gdx::bind_property(c, "puppet_clips_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_puppet_clips_path",
                     "get_puppet_clips_path", gdx::kHintFile, "*.txt");
  gdx::bind_property(c, "tracker_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_tracker_path", "get_tracker_path",
                     gdx::kHintFile, "*.onnx");
  gdx::bind_enum_property(c, "puppet_drive", "set_puppet_drive", "get_puppet_drive", "PuppetDrive",
                          "Kinematic,Physical,Tracked");
  gdx::bind_property(c, "balance_assist", GDEXTENSION_VARIANT_TYPE_FLOAT, "set_balance_assist", "get_balance_assist",
                     gdx::kHintRange, "0,1,0.05");
  gdx::bind_property(c, "team_color", GDEXTENSION_VARIANT_TYPE_COLOR, "set_team_color", "get_team_color");

  gdx::bind_signal(c, "mode_changed", {{"mode", GDEXTENSION_VARIANT_TYPE_INT}});
  gdx::bind_virtual<&F::_ready>("_ready");
  gdx::bind_virtual<&F::_get_configuration_warnings>("_get_configuration_warnings");
}

AIPArena* AIPFighter::arena() const { return gdx::instance_of<AIPArena>(arena_object_); }

AIPArena* AIPFighter::parent_arena() const { return gdx::instance_of<AIPArena>(gdx::node_get_parent(owner())); }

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
  if (p_mode < 0 || p_mode >= kControlCount) {
    refuse("control_mode " + std::to_string(p_mode) + " refused: expected AIPFighter." + allowed(kControlConstants, kControlCount) +
           "; it stays " + kControlConstants[mode_]);
    return;
  }
  mode_ = p_mode;
  apply();
}

void AIPFighter::set_policy_path(const std::string& p_path) {
  policy_path_ = p_path;
  apply();
}

void AIPFighter::set_control(int64_t p_mode, const std::string& p_policy_path) {
  if (p_mode < 0 || p_mode >= kControlCount) {
    refuse("control_mode " + std::to_string(p_mode) + " refused: expected AIPFighter." + allowed(kControlConstants, kControlCount) +
           "; it stays " + kControlConstants[mode_]);
    return;
  }
  mode_ = p_mode;
  policy_path_ = p_policy_path;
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
  if (p_drive < 0 || p_drive >= kDriveCount) {
    refuse("puppet_drive " + std::to_string(p_drive) + " refused: expected AIPFighter." + allowed(kDriveConstants, kDriveCount) +
           "; it stays " + kDriveConstants[drive_]);
    return;
  }
  drive_ = p_drive;
  AIPArena* a = arena();
  std::string error;
  if (a && a->core() && index_ >= 0 && !a->core()->set_puppet_drive(index_, PuppetDrive(drive_), &error)) refuse(error);
  gdx::node_update_configuration_warnings(owner());
}

void AIPFighter::set_balance_assist(double p_strength) {
  if (!(p_strength >= 0.0 && p_strength <= 1.0)) {
    refuse("balance_assist " + number(p_strength) + " refused: expected a strength from 0 (none) to 1; it stays " +
           number(assist_));
    return;
  }
  assist_ = p_strength;
  AIPArena* a = arena();
  if (a && a->core() && index_ >= 0) a->core()->set_balance_assist(index_, BalanceAssist{assist_});
}

void AIPFighter::_ready() {
  // The arena attaches its fighters when its model loads; a fighter added later asks for it.
  if (arena()) return;
  if (AIPArena* a = gdx::instance_of<AIPArena>(gdx::node_get_parent(owner())))
    if (a->is_loaded()) a->attach_fighters();
}

void AIPFighter::attach(AIPArena* p_arena, int p_index, const std::string& p_problem) {
  arena_object_ = p_arena ? p_arena->owner() : nullptr;
  index_ = p_index;
  attach_problem_ = p_problem;
  apply();
  // The fighters the arena offers may have changed: the inspector asks _validate_property again.
  gdx::object_notify_property_list_changed(owner());
  gdx::node_update_configuration_warnings(owner());
}

bool AIPFighter::_validate_property(const std::string& p_name, uint32_t* r_hint, std::string* r_hint_string) const {
  if (p_name != "fighter") return false;
  AIPArena* a = parent_arena();
  if (!a || !a->core() || a->core()->fighter_count() == 0) return false;
  std::string names;
  for (int f = 0; f < a->core()->fighter_count(); ++f) names += (f ? "," : "") + a->core()->layout(f).name;
  *r_hint = gdx::kHintEnum;
  *r_hint_string = names;
  return true;
}

std::vector<std::string> AIPFighter::configuration_warnings() const {
  std::vector<std::string> out;
  if (!parent_arena()) {
    out.push_back("AIPFighter drives a boxer of its parent AIPArena: make it a direct child of one.");
    return out;
  }
  if (!attach_problem_.empty()) out.push_back(attach_problem_);
  if (mode_ == int64_t(ControlMode::kPolicy) && policy_path_.empty())
    out.push_back("control_mode is CONTROL_POLICY but policy_path is empty: the boxer stays passive.");
  if (!policy_error_.empty()) out.push_back("policy_path: " + policy_error_);
  if (mode_ == int64_t(ControlMode::kPuppet) && puppet_clips_path_.empty())
    out.push_back("control_mode is CONTROL_PUPPET but puppet_clips_path is empty: the boxer stays passive.");
  if (mode_ == int64_t(ControlMode::kCommanded))
    for (const auto& [path, what] : {std::pair{&policy_path_, "policy_path (the commander)"},
                                     std::pair{&puppet_clips_path_, "puppet_clips_path"}, std::pair{&tracker_path_, "tracker_path"}})
      if (path->empty()) out.push_back(std::string("control_mode is CONTROL_COMMANDED but ") + what + " is empty: the boxer stays passive.");
  if (!clips_error_.empty()) out.push_back("puppet_clips_path: " + clips_error_);
  if (mode_ == int64_t(ControlMode::kPuppet) && drive_ == int64_t(PuppetDrive::kTracked) && tracker_path_.empty())
    out.push_back("puppet_drive is PUPPET_DRIVE_TRACKED but tracker_path is empty: the drive falls back to physical.");
  if (!tracker_error_.empty()) out.push_back("tracker_path: " + tracker_error_);
  return out;
}

void AIPFighter::apply() {
  AIPArena* a = arena();
  Arena* core = a ? a->core() : nullptr;
  if (!core || index_ < 0) {
    gdx::node_update_configuration_warnings(owner());
    return;
  }
  last_error_.clear();
  policy_error_.clear();
  clips_error_.clear();
  tracker_error_.clear();
  std::string error;

  // Policy: refused models (another arena, another role...) leave the fighter without one (and
  // so passive in policy mode). In commanded mode policy_path is the commander.
  std::unique_ptr<Policy> policy;
  std::unique_ptr<Commander> commander;
  const bool commanded = mode_ == int64_t(ControlMode::kCommanded);
  core->set_mode(index_, ControlMode::kPassive, nullptr);  // so that replacing the models is no loss to report
  if (!policy_path_.empty() && commanded) {
    commander = load_model<Commander>(policy_path_, core->contract(), &error);
    if (commander && !commander->fits(fighter_, &error)) commander.reset();
  } else if (!policy_path_.empty()) {
    policy = load_model<Policy>(policy_path_, core->contract(), &error);
    if (policy && !policy->fits(fighter_, &error)) policy.reset();
  }
  if (!policy_path_.empty() && !policy && !commander) {
    policy_error_ = error;
    refuse(error);
  }
  core->set_policy(index_, std::move(policy));
  core->set_commander(index_, std::move(commander));

  std::unique_ptr<Puppet> puppet;
  if (!puppet_clips_path_.empty()) {
    std::unique_ptr<std::vector<PuppetClip>> clips;
    std::string text;
    if (gdx::read_file(puppet_clips_path_, &text, &error)) {
      clips = parse_puppet_clips(text, puppet_clips_path_, &error);
      if (clips && !check_reference_clips(*clips, core->layout(index_).hinges, puppet_clips_path_, &error)) clips.reset();
    } else
      error = puppet_clips_path_ + ": cannot open the puppet clip library: " + error;
    if (!clips) {
      clips_error_ = error;
      refuse(error);
    } else {
      puppet = std::make_unique<Puppet>(std::move(*clips), int(core->layout(index_).qpos_index.size()));
      if (puppet->commands().empty()) {
        clips_error_ = "puppet clips '" + puppet_clips_path_ + "' hold no clip for this boxer's " +
                       std::to_string(core->layout(index_).qpos_index.size()) + " qpos values";
        refuse(clips_error_);
        puppet.reset();
      }
    }
  }
  core->set_puppet(index_, std::move(puppet));

  // Tracker: a refused one leaves the tracked drive without one (and so physical).
  std::unique_ptr<Tracker> tracker;
  if (!tracker_path_.empty()) {
    tracker = load_model<Tracker>(tracker_path_, core->contract(), &error);
    if (!tracker) {
      tracker_error_ = error;
      refuse(error);
    }
  }
  core->set_puppet_drive(index_, PuppetDrive::kPhysical);  // so that replacing the tracker is no loss to report
  core->set_tracker(index_, std::move(tracker));
  if (!core->set_puppet_drive(index_, PuppetDrive(drive_), &error)) refuse(error);
  core->set_balance_assist(index_, BalanceAssist{assist_});
  // A commander follows another tracker than it trained with: it runs, but say so.
  if (core->commander(index_) && core->tracker(index_) && !core->commander(index_)->trained_with(*core->tracker(index_), &error))
    GDX_WARNING("AIPFighter '" + fighter_ + "': " + error);

  if (!core->set_mode(index_, ControlMode(mode_), &error)) refuse(error);
  Variant mode(int64_t(core->mode(index_)));
  gdx::emit_signal(owner(), gdx::StringName("mode_changed"), &mode, 1);
  gdx::node_update_configuration_warnings(owner());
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

double AIPFighter::face_turn_rate(const gdx::Vector3& p_target) const {
  AIPArena* a = arena();
  if (!a || !a->core() || index_ < 0) return 0.0;
  const auto& q = a->core()->layout(index_).qpos_index;
  const double* qpos = a->core()->world().data()->qpos;
  double root[7], target[3];
  for (int k = 0; k < 7; ++k) root[k] = qpos[q[size_t(k)]];
  convert::position_from_godot(p_target, target);
  // A puppet turns from where its clip faces (aip::face): a tracked body lags its reference.
  if (const aip::Puppet* p = a->core()->puppet(index_)) return aip::face_turn_rate(p->facing(), p->pose(), target);
  return aip::face_turn_rate(root, target);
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
  Arena* core = (a && index_ >= 0) ? a->core() : nullptr;
  const Policy* p = core ? core->policy(index_) : nullptr;
  const Commander* c = core ? core->commander(index_) : nullptr;
  if (p)
    for (const auto& [k, v] : p->metadata()) out.set(Variant(k), Variant(v));
  else if (c)
    for (const auto& [k, v] : c->metadata()) out.set(Variant(k), Variant(v));
  return out;
}

double AIPFighter::get_policy_usec() const {
  AIPArena* a = arena();
  Arena* core = (a && index_ >= 0) ? a->core() : nullptr;
  if (const Policy* p = core ? core->policy(index_) : nullptr) return p->last_run_usec();
  if (const Commander* c = core ? core->commander(index_) : nullptr) return c->last_run_usec();
  return 0.0;
}

}  // namespace aip
