// The boxing arena at runtime: a MuJoCo world holding several fighters, each driven by an ONNX
// policy, the player's puppet (clips, moved by one of the PuppetDrives), a commander choosing its
// clips for the tracker to follow (ControlMode::kCommanded), or nothing. The
// fighters' names (bodies, joints, actuators, feet, gloves) are read from the model's own custom
// text fields (written by aip.character), so the C++ side keeps no second list of them. Plain
// C++: no Godot headers.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mujoco_world.h"
#include "puppet.h"
#include "rules.h"

namespace aip {

class Commander;
class Policy;
class Puppet;
class Tracker;

// Where one fighter lives in the arena model's arrays.
struct FighterLayout {
  std::string name;                // e.g. "red"
  std::vector<int> qpos_index;     // root pos (3), root quat (4), hinges: the policy's qpos input
  std::vector<int> qvel_index;     // root lin vel (3), root ang vel (3), hinges
  std::vector<HingeRange> hinges;  // name and model range of each hinge, in qpos order
  std::vector<int> body_ids;       // in the model's aip:bodies order
  std::vector<int> actuator_ids;   // in the model's aip:actuators order
  std::vector<double> ctrl_low, ctrl_high;
  std::vector<int> fall_geom_ids;  // geoms of bodies other than the feet
  std::vector<int> foot_body_ids;
  std::vector<int> glove_geom_ids;
  std::vector<int> target_body_ids;  // head and torso: where a glove scores a hit
  std::vector<int> target_geom_ids;  // every geom of those bodies
};

// Everything a policy must agree with to drive a fighter of this arena.
struct PolicyContract {
  std::string arena_sha256;
  std::vector<std::string> bodies, joints, actuators;
  double timestep_s = 0;
  int nq = 0, nv = 0, nbody = 0, nu = 0;  // per fighter
};

// Raw state of one fighter as the exported policy takes it (float32, world frame, z up).
struct RawState {
  std::vector<float> qpos, qvel, xpos;
};

// kCommanded: the fighter's Commander picks its clip player's (Puppet's) commands every
// decision_steps() policy steps from its state and its opponent's (with commit_moves(), only at
// those steps on which the clip player plays the looping guard), auto-face turns the clips toward
// the opponent, and its Tracker moves the body along them as PuppetDrive::kTracked does, in the
// trainer's order (aip.tracked_drive; docs/godot_runtime.md "Commanded fighters").
enum class ControlMode { kPassive, kPolicy, kPuppet, kCommanded };
const char* control_mode_name(ControlMode p_mode);

// How a puppet moves its fighter.
//  kKinematic: the clip's pose is written into MuJoCo before every physics step. Exact, but of
//    unbounded strength: an opponent in its way is shoved aside by whatever force it takes.
//  kPhysical: the fighter stays a simulated body of its own mass. Its actuators track the clip's
//    joint angles, gravity is cancelled on its bodies, and a spring-damper of bounded force pulls
//    its root body toward the clip's root, so it pushes and is pushed like a boxer.
//  kTracked: the fighter is a plain simulated body of its own mass (no gravity cancelled, no root
//    spring): every policy step its Tracker turns its raw state and the clip's next frames (the
//    puppet peeked at the tracker's offsets) into ctrl. It keeps its balance, or falls, by itself.
//    The clip waits for the body (max_lag_m) as with kPhysical.
enum class PuppetDrive { kKinematic, kPhysical, kTracked };
const char* puppet_drive_name(PuppetDrive p_drive);

struct HitEvent {
  int attacker = -1;
  int target = -1;
  int glove_geom = -1;   // MuJoCo geom id of the glove that struck
  int target_body = -1;  // MuJoCo body id that was struck
  double speed_mps = 0;  // the glove's closing speed on it (docs/rules.md)
};

struct TickStats {
  double physics_usec = 0;
  double policy_usec = 0;
  int policy_steps = 0;
  bool diverged = false;
};

class Arena {
 public:
  // Loads the arena MJCF; null and r_error (with the reason) if it cannot be used. A model without
  // the aip: custom text is a plain world with no fighters.
  static std::unique_ptr<Arena> load_file(const std::string& p_path, std::string* r_error);
  // The arena file's bytes, read by the caller (Godot's file API); p_name names it in messages.
  // Its sha256 is over these bytes, as load_file's over the file.
  static std::unique_ptr<Arena> load_buffer(const std::string& p_name, const std::string& p_bytes, std::string* r_error);
  static std::unique_ptr<Arena> load_string(const std::string& p_xml, std::string* r_error);
  ~Arena();

  World& world() { return *world_; }
  const World& world() const { return *world_; }
  const std::string& model_sha256() const { return sha256_; }
  PolicyContract contract() const;

  int fighter_count() const { return int(fighters_.size()); }
  int fighter_index(const std::string& p_name) const;
  const FighterLayout& layout(int p_fighter) const { return fighters_[p_fighter].layout; }
  ControlMode mode(int p_fighter) const { return fighters_[p_fighter].mode; }
  const Policy* policy(int p_fighter) const { return fighters_[p_fighter].policy.get(); }
  Puppet* puppet(int p_fighter) { return fighters_[p_fighter].puppet.get(); }
  const Tracker* tracker(int p_fighter) const { return fighters_[p_fighter].tracker.get(); }
  Commander* commander(int p_fighter) { return fighters_[p_fighter].commander.get(); }
  // The action its commander chose at its last decision (-1 before the first; 0: no new command).
  int last_action(int p_fighter) const { return fighters_[p_fighter].last_action; }
  // How many decisions its commander has taken (a commander committed to a move takes none).
  int decision_count(int p_fighter) const { return fighters_[p_fighter].decision_count; }

  // Puts a policy (already checked against contract()) in charge of a fighter.
  void set_policy(int p_fighter, std::unique_ptr<Policy> p_policy);
  void set_puppet(int p_fighter, std::unique_ptr<Puppet> p_puppet);
  // The tracker (already checked against contract()) that moves the fighter's body along its
  // puppet's clips under PuppetDrive::kTracked. Removing it while tracked falls back to kPhysical.
  void set_tracker(int p_fighter, std::unique_ptr<Tracker> p_tracker);
  // The commander (already checked against contract()) of a fighter in kCommanded mode; it needs
  // the fighter's puppet clips and tracker too. Removing it while commanded leaves it passive.
  void set_commander(int p_fighter, std::unique_ptr<Commander> p_commander);
  // kTracked without a tracker falls back to kPhysical and says why.
  bool set_puppet_drive(int p_fighter, PuppetDrive p_drive, std::string* r_error = nullptr);
  PuppetDrive puppet_drive(int p_fighter) const { return fighters_[p_fighter].drive; }
  PuppetDriveGains puppet_gains;
  // Balance help for a fighter that is not a puppet (see BalanceAssist); strength is clamped to [0, 1].
  void set_balance_assist(int p_fighter, const BalanceAssist& p_assist);
  const BalanceAssist& balance_assist(int p_fighter) const { return fighters_[p_fighter].assist; }
  // Switching to kPolicy or kPuppet without one falls back to kPassive and says why; so does
  // kCommanded without a commander, puppet clips or tracker, or with clips lacking a command of the
  // commander's.
  bool set_mode(int p_fighter, ControlMode p_mode, std::string* r_error);

  void gather(int p_fighter, RawState* r_state) const;
  // Why a fighter's controller gave up during a tick (e.g. its policy failed and it went passive);
  // taking it clears it.
  std::string take_fighter_error(int p_fighter);
  // Advances p_substeps physics steps; controllers run every policy_decimation() steps, on the
  // state reached so far, exactly as in training. A divergence resets the bout and is counted.
  TickStats tick(int p_substeps, std::string* r_error);
  // Back to the stand keyframe; controllers restart their clocks.
  void reset_bout();

  // Sim steps per controller step (1 / (timestep * policy rate)); 4 for 120 Hz and 30 Hz.
  int policy_decimation() const { return decimation_; }
  void set_policy_decimation(int p_steps) { decimation_ = p_steps < 1 ? 1 : p_steps; }
  long step_count() const { return steps_; }
  int bout_count() const { return bouts_; }

  // A fighter has fallen when a geom of a body other than its feet is within fall_margin_m of the
  // floor (its lowest point, from shape and pose: geom_lowest_point, the training's
  // early-termination rule; docs/rules.md).
  bool fallen(int p_fighter) const;
  double fall_margin_m = rules::kFallMarginM;
  // Hits found during the last tick (docs/rules.md, the trainer's aip.strikes): at the end of
  // every policy step, a glove that has begun to touch a head or torso body of another fighter
  // since the last policy step, closing on it at hit_speed_mps or faster (finite differences
  // over the policy step), scores once.
  const std::vector<HitEvent>& hits() const { return hits_; }
  double hit_speed_mps = rules::kHitSpeedMS;
  // After the state was written from outside (qpos set by hand, then kinematics): the glove and
  // target poses the next hit evaluation measures speeds from are these. Touches are kept.
  void rebase_hits();
  // The hit rule now, against the poses of the last evaluation p_dt_s ago (what tick() does at the
  // end of every policy step): its hits replace hits(). For replays of recorded states.
  const std::vector<HitEvent>& evaluate_hits(double p_dt_s);

  // The balance assist's world torque on the fighter's root for the current state (zero when it
  // is off or the fighter leans within the free lean): rules.h balance_torque on the fighter's
  // centre of mass, the midpoint of its feet and its root's rotation and angular velocity.
  void balance_assist_torque(int p_fighter, double* r_torque) const;
  // The physical puppet drive's world force and torque on the fighter's root toward the clip's
  // pose p_qpos (fighter qpos layout) moving at p_qvel (qvel layout), for the current state.
  void puppet_root_wrench(int p_fighter, const double* p_qpos, const double* p_qvel, double* r_force,
                          double* r_torque) const;

 private:
  struct Fighter {
    FighterLayout layout;
    ControlMode mode = ControlMode::kPassive;
    std::unique_ptr<Policy> policy;
    std::unique_ptr<Puppet> puppet;
    std::unique_ptr<Tracker> tracker;
    std::unique_ptr<Commander> commander;
    int last_action = -1;
    int decision_count = 0;
    PuppetDrive drive = PuppetDrive::kPhysical;
    BalanceAssist assist;
    std::vector<int> subtree_bodies;   // every body under the root (gravity is cancelled on these)
    double mass = 0;                   // of the whole subtree
    std::vector<double> passive_ctrl;  // the stand keyframe's ctrl (or zeros)
    std::string error;                 // set when the controller gave up during a tick
  };
  Arena() = default;
  static std::unique_ptr<Arena> from_world(std::unique_ptr<World> p_world, const std::string& p_bytes, std::string* r_error);
  bool build_layouts(std::string* r_error);
  void run_controllers(TickStats* r_stats);
  // ctrl of a tracked puppet for this policy step; false with the reason when its tracker fails.
  bool track_puppet(int p_fighter, std::vector<double>* r_ctrl, std::string* r_error);
  // The first game tick of a commanded fighter's policy step: at a decision step its commander's
  // action goes to its puppet; auto-face turns the puppet toward the opponent's root. r_decided:
  // whether its commander ran.
  bool command_fighter(int p_fighter, bool* r_decided, std::string* r_error);
  // Whether a commanded fighter decides at this policy step (aip.commanded_fighters.decides).
  bool decides(const Fighter& p_fighter) const;
  // Whether a fighter's body follows its puppet by its tracker (a tracked puppet or a commanded fighter).
  static bool follows_by_tracker(const Fighter& p_fighter);
  // One physics step of a physical puppet toward the clip's pose p_qpos (velocity p_qvel).
  void drive_puppet(Fighter& p_fighter, const double* p_qpos, const double* p_qvel);
  // One physics step of balance help for a fighter that is not a puppet.
  void assist_balance(const Fighter& p_fighter);
  void clear_applied_forces(const Fighter& p_fighter);
  // The hit rule at the end of a policy step, p_dt_s after the last evaluation: adds to hits_.
  void detect_hits(double p_dt_s);

  std::unique_ptr<World> world_;
  std::string sha256_;
  std::vector<std::string> bodies_, joints_, actuators_;
  std::vector<Fighter> fighters_;
  std::vector<HitEvent> hits_;
  int stand_key_ = -1;
  int floor_geom_ = -1;
  int decimation_ = 4;
  long steps_ = 0;
  int bouts_ = 0;
  std::vector<std::vector<bool>> touching_;  // [glove geom][body]: touching at the last evaluation (hits count once)
  std::vector<double> hit_geom_xpos_;        // geom positions at the last hit evaluation
  long hit_step_ = 0;                        // step_count() at the last hit evaluation
};

}  // namespace aip
