// AIPFighter (Node3D, child of AIPArena): one boxer of the arena model and what drives it: an
// exported ONNX policy, the player's puppet (moved kinematically, physically or by a tracker), a
// commander choosing its puppet's clips for its tracker to follow, or nothing. The node follows the boxer's pelvis so
// cameras and HUD elements can be attached to it.
#pragma once

#include <string>
#include <vector>

#include "gdx/classdb.h"

namespace aip {

class AIPArena;

class AIPFighter : public gdx::Wrapped {
 public:
  static constexpr const char* kClassName = "AIPFighter";
  static constexpr const char* kParentName = "Node3D";
  static void bind();

  // Properties.
  void set_fighter(const std::string& p_name);
  std::string get_fighter() const { return fighter_; }
  void set_control_mode(int64_t p_mode);
  int64_t get_control_mode() const { return mode_; }
  void set_policy_path(const std::string& p_path);
  std::string get_policy_path() const { return policy_path_; }
  void set_puppet_clips_path(const std::string& p_path);
  std::string get_puppet_clips_path() const { return puppet_clips_path_; }
  void set_tracker_path(const std::string& p_path);
  std::string get_tracker_path() const { return tracker_path_; }
  void set_puppet_drive(int64_t p_drive);
  int64_t get_puppet_drive() const { return drive_; }
  void set_balance_assist(double p_strength);
  double get_balance_assist() const { return assist_; }
  void set_team_color(const gdx::Color& p_color) { team_color_ = p_color; }
  gdx::Color get_team_color() const { return team_color_; }

  // Methods.
  // The mode and its model (policy or commander) in one step, so neither is loaded under the other.
  void set_control(int64_t p_mode, const std::string& p_policy_path);
  bool command(const std::string& p_move);
  void set_turn_rate(double p_radians_per_s);
  std::string get_current_command() const;
  gdx::Array get_commands() const;
  int64_t get_active_mode() const;  // what actually drives it (after any fall-back)
  bool is_fallen() const;
  gdx::Vector3 get_root_position() const;
  double get_heading() const;  // yaw of the boxer's forward axis, Godot frame (radians about +y)
  // Auto-face: the turn rate toward p_target (Godot frame), the rule the trainer's partners turn by.
  double face_turn_rate(const gdx::Vector3& p_target) const;
  std::string get_last_error() const { return last_error_; }
  gdx::Dictionary get_policy_metadata() const;
  double get_policy_usec() const;
  int64_t get_fighter_index() const { return index_; }
  // What the editor shows on the node (a fighter outside an arena, a missing or refused policy,
  // clips or tracker); also _get_configuration_warnings.
  gdx::PackedStringArray get_configuration_warnings() const { return gdx::PackedStringArray(configuration_warnings()); }

  void _ready();
  gdx::PackedStringArray _get_configuration_warnings() const { return get_configuration_warnings(); }
  // The inspector's `fighter` is a choice among the parent arena's fighters once its model loaded.
  bool _validate_property(const std::string& p_name, uint32_t* r_hint, std::string* r_hint_string) const;

  // For AIPArena: binds this node to fighter p_index of the arena (or -1, with p_problem saying
  // why), applying mode, policy and puppet; every refusal is reported and leaves the fighter passive.
  void attach(AIPArena* p_arena, int p_index, const std::string& p_problem = "");
  void follow_root();
  // A problem found while the arena ran this fighter (reported through Godot's error output).
  void report(const std::string& p_message) { refuse(p_message); }

 private:
  void apply();
  void refuse(const std::string& p_message);
  std::vector<std::string> configuration_warnings() const;
  AIPArena* parent_arena() const;  // the AIPArena this node is a child of, if any

  std::string fighter_ = "red";
  int64_t mode_ = 0;  // 0 passive, 1 policy, 2 puppet, 3 commanded (ControlMode order)
  std::string policy_path_;
  std::string puppet_clips_path_;
  std::string tracker_path_;
  int64_t drive_ = 1;  // PuppetDrive order: 0 kinematic, 1 physical, 2 tracked
  double assist_ = 0;  // BalanceAssist strength
  gdx::Color team_color_{0.8f, 0.1f, 0.1f, 1.0f};
  AIPArena* arena() const;  // the arena this fighter is attached to, if it still exists
  GDExtensionObjectPtr arena_object_ = nullptr;
  int index_ = -1;
  std::string last_error_;
  // Why the last apply() refused each file, and why the arena could not attach this node.
  std::string policy_error_, clips_error_, tracker_error_, attach_problem_;
};

}  // namespace aip
