#include "puppet.h"

#include <mujoco/mujoco.h>

#include "aip_rules.gen.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace aip {

namespace {

// Yaw of the root's forward axis (local +x) for a wxyz quaternion.
double heading(const double* q) {
  const double fx = 1 - 2 * (q[2] * q[2] + q[3] * q[3]);
  const double fy = 2 * (q[1] * q[2] + q[0] * q[3]);
  return std::atan2(fy, fx);
}

void yaw_quat(double p_yaw, double* r_q) {
  r_q[0] = std::cos(0.5 * p_yaw);
  r_q[1] = 0;
  r_q[2] = 0;
  r_q[3] = std::sin(0.5 * p_yaw);
}

// Normalised linear interpolation of unit quaternions (shortest way round).
void nlerp(const double* a, const double* b, double t, double* r) {
  const double sign = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]) < 0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) r[i] = (1 - t) * a[i] + t * sign * b[i];
  mju_normalize4(r);
}

}  // namespace

// The clip library's reader, over a file or a text.
static std::unique_ptr<std::vector<PuppetClip>> read_puppet_clips(std::istream& p_in, const std::string& p_source, std::string* r_error);

std::unique_ptr<std::vector<PuppetClip>> load_puppet_clips(const std::string& p_path, std::string* r_error) {
  std::ifstream in(p_path);
  if (!in) {
    if (r_error) *r_error = p_path + ": cannot open the puppet clip library";
    return nullptr;
  }
  return read_puppet_clips(in, p_path, r_error);
}

std::unique_ptr<std::vector<PuppetClip>> parse_puppet_clips(const std::string& p_text, const std::string& p_source,
                                                            std::string* r_error) {
  std::istringstream in(p_text);
  return read_puppet_clips(in, p_source, r_error);
}

static std::unique_ptr<std::vector<PuppetClip>> read_puppet_clips(std::istream& p_in, const std::string& p_source, std::string* r_error) {
  auto fail = [&](int p_line, const std::string& p_what) {
    if (r_error) *r_error = p_source + (p_line > 0 ? ":" + std::to_string(p_line) : "") + ": " + p_what;
    return nullptr;
  };
  auto clips = std::make_unique<std::vector<PuppetClip>>();
  std::string line;
  int line_no = 0;
  if (!std::getline(p_in, line) || line.rfind("aip-puppet-clips 1", 0) != 0)
    return fail(1, "expected the header 'aip-puppet-clips 1', found '" + line.substr(0, 40) + "'");
  ++line_no;
  while (std::getline(p_in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::istringstream head(line);
    std::string word;
    PuppetClip clip;
    int frames = 0, loop = 0;
    head >> word >> clip.name >> clip.command >> clip.fps >> frames >> clip.nq >> loop;
    if (word != "clip" || head.fail() || frames <= 0 || clip.nq < 7 || clip.fps <= 0)
      return fail(line_no, "expected 'clip <name> <command> <fps> <frames> <nq> <loop>', found '" + line.substr(0, 60) + "'");
    clip.loop = loop != 0;
    clip.frames.reserve(size_t(frames) * size_t(clip.nq));
    clip.first_line = line_no + 1;
    for (int f = 0; f < frames; ++f) {
      if (!std::getline(p_in, line)) return fail(line_no, "clip '" + clip.name + "' ends after " + std::to_string(f) + " of " + std::to_string(frames) + " frames");
      ++line_no;
      std::istringstream row(line);
      for (int k = 0; k < clip.nq; ++k) {
        double v;
        if (!(row >> v) || !std::isfinite(v))
          return fail(line_no, "expected " + std::to_string(clip.nq) + " finite numbers in frame " + std::to_string(f) + " of clip '" + clip.name + "'");
        clip.frames.push_back(v);
      }
    }
    clips->push_back(std::move(clip));
  }
  if (clips->empty()) return fail(line_no, "no clips in the library");
  return clips;
}

bool check_reference_clips(const std::vector<PuppetClip>& p_clips, const std::vector<HingeRange>& p_hinges,
                           const std::string& p_source, std::string* r_error) {
  const int nq = 7 + int(p_hinges.size());
  auto fail = [&](const PuppetClip& p_clip, int p_frame, const std::string& p_what) {
    if (r_error) {
      const std::string line = p_clip.first_line > 0 ? ":" + std::to_string(p_clip.first_line + p_frame) : "";
      *r_error = p_source + line + ": clip '" + p_clip.name + "' frame " + std::to_string(p_frame) + ": " + p_what;
    }
    return false;
  };
  auto fixed3 = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    return std::string(buf);
  };
  for (const PuppetClip& c : p_clips) {
    if (c.nq != nq) continue;
    // the hinges of every frame first, then the root's steps (the trainer's order)
    for (int f = 0; f < c.frame_count(); ++f) {
      const double* q = c.frames.data() + size_t(f) * size_t(nq);
      for (size_t j = 0; j < p_hinges.size(); ++j) {
        const HingeRange& h = p_hinges[j];
        const double v = q[7 + j];
        if (std::max(h.low - v, v - h.high) > rules::kReferenceRangeToleranceRad)
          return fail(c, f, "hinge " + h.name + " = " + fixed3(v) + " rad is outside its range [" + fixed3(h.low) + ", " +
                                fixed3(h.high) + "] (tolerance " + fixed3(rules::kReferenceRangeToleranceRad) + ")");
      }
    }
    for (int f = 1; f < c.frame_count(); ++f) {
      const double* q = c.frames.data() + size_t(f) * size_t(nq);
      const double* p = q - nq;
      const double jump = std::sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) + (q[2] - p[2]) * (q[2] - p[2]));
      if (jump > rules::kReferenceMaxRootJumpM)
        return fail(c, f, "the root jumps " + fixed3(jump) + " m from the frame before (at most " +
                              fixed3(rules::kReferenceMaxRootJumpM) + " m)");
    }
  }
  return true;
}

Puppet::Puppet(std::vector<PuppetClip> p_clips, int p_nq) : nq_(p_nq) {
  auto clips = std::make_shared<std::vector<PuppetClip>>();
  for (PuppetClip& c : p_clips)
    if (c.nq == p_nq && c.frame_count() > 0) clips->push_back(std::move(c));
  clips_ = std::move(clips);
  pose_.assign(size_t(nq_), 0.0);
  last_pose_ = pose_;
  pose_[3] = last_pose_[3] = 1.0;
}

std::vector<std::string> Puppet::commands() const {
  std::vector<std::string> out;
  for (const PuppetClip& c : *clips_) {
    bool seen = false;
    for (const std::string& s : out) seen = seen || s == c.command;
    if (!seen) out.push_back(c.command);
  }
  return out;
}

int Puppet::find_clip(const std::string& p_command) const {
  // Clips of one command take turns so that repeated jabs are not all the same jab.
  std::vector<int> matches;
  for (int i = 0; i < int(clips_->size()); ++i)
    if ((*clips_)[size_t(i)].command == p_command) matches.push_back(i);
  if (matches.empty()) return -1;
  return matches[counter_ % matches.size()];
}

bool Puppet::command(const std::string& p_command, std::string* r_error) {
  const int clip = find_clip(p_command);
  if (clip < 0) {
    if (r_error) {
      std::string known;
      for (const std::string& c : commands()) known += (known.empty() ? "" : ", ") + c;
      *r_error = "unknown puppet command '" + p_command + "'; known: " + (known.empty() ? "none (no clips)" : known);
    }
    return false;
  }
  if (p_command == current_command_ && now_.clip >= 0 && (*clips_)[size_t(now_.clip)].loop) return true;  // keep looping
  ++counter_;
  current_command_ = p_command;
  start(clip, pose_.data());
  return true;
}

void Puppet::reset(const double* p_qpos) {
  start_pose_.clear();
  pose_.assign(p_qpos, p_qpos + nq_);
  last_pose_ = pose_;
  now_ = Playing();
  before_ = Playing();
  blend_left_ = 0;
  current_command_ = "guard";
  const int guard = find_clip("guard");
  if (guard >= 0) {
    start(guard, p_qpos);
    start_pose_ = pose_;
    blend_left_ = blend_s;
  }
}

void Puppet::start(int p_clip, const double* p_from_qpos) {
  // Mid-blend the pose reached is the blend's source, held, so that the clip before the last one
  // does not drop out of the mix at once; otherwise the clip before plays on under the blend.
  const bool mid_blend = blend_left_ > 0 && now_.clip >= 0;
  before_ = mid_blend ? Playing() : now_;
  if (mid_blend) {
    start_pose_ = pose_;
  } else if (before_.clip >= 0) {
    start_pose_.clear();
  }
  blend_left_ = (before_.clip >= 0 || !start_pose_.empty()) ? blend_s : 0.0;
  const PuppetClip& c = (*clips_)[size_t(p_clip)];
  now_ = Playing();
  now_.clip = p_clip;
  now_.anchor_yaw = heading(p_from_qpos + 3) - heading(c.frames.data() + 3);
  now_.anchor_xy[0] = p_from_qpos[0];
  now_.anchor_xy[1] = p_from_qpos[1];
}

void Puppet::sample(const Playing& p_play, double* r_qpos) const {
  const PuppetClip& c = (*clips_)[size_t(p_play.clip)];
  const int n = c.frame_count();
  double f = p_play.time * c.fps;
  if (f > n - 1) f = n - 1;  // looping clips restart (blended) in advance()
  const int i0 = int(std::floor(f)), i1 = i0 + 1 < n ? i0 + 1 : i0;
  const double t = f - i0;
  const double* a = c.frames.data() + size_t(i0) * nq_;
  const double* b = c.frames.data() + size_t(i1) * nq_;
  const double* first = c.frames.data();
  // Root: the clip's displacement from its first frame, turned by anchor_yaw, from the anchor.
  const double dx = (1 - t) * a[0] + t * b[0] - first[0], dy = (1 - t) * a[1] + t * b[1] - first[1];
  const double cy = std::cos(p_play.anchor_yaw), sy = std::sin(p_play.anchor_yaw);
  r_qpos[0] = p_play.anchor_xy[0] + cy * dx - sy * dy;
  r_qpos[1] = p_play.anchor_xy[1] + sy * dx + cy * dy;
  r_qpos[2] = (1 - t) * a[2] + t * b[2];
  double q[4], yaw[4];
  nlerp(a + 3, b + 3, t, q);
  yaw_quat(p_play.anchor_yaw, yaw);
  mju_mulQuat(r_qpos + 3, yaw, q);
  for (int k = 7; k < nq_; ++k) r_qpos[k] = (1 - t) * a[k] + t * b[k];
}

void Puppet::step(double p_dt) {
  last_pose_ = pose_;
  if (now_.clip >= 0) {
    // Turning: the anchor turns about where the puppet stands, so the root does not jump.
    const double turn = turn_rate * p_dt;
    if (turn != 0) {
      const double ox = now_.anchor_xy[0] - pose_[0], oy = now_.anchor_xy[1] - pose_[1];
      now_.anchor_xy[0] = pose_[0] + std::cos(turn) * ox - std::sin(turn) * oy;
      now_.anchor_xy[1] = pose_[1] + std::sin(turn) * ox + std::cos(turn) * oy;
      now_.anchor_yaw += turn;
    }
    now_.time += p_dt;
    const PuppetClip& c = (*clips_)[size_t(now_.clip)];
    std::vector<double> target(static_cast<size_t>(nq_));
    sample(now_, target.data());
    if (blend_left_ > 0 && (before_.clip >= 0 || !start_pose_.empty())) {
      std::vector<double> old(static_cast<size_t>(nq_));
      if (before_.clip >= 0) {
        before_.time += p_dt;
        sample(before_, old.data());
      } else {
        old = start_pose_;
      }
      blend_left_ = std::max(0.0, blend_left_ - p_dt);
      const double w = blend_s > 0 ? 1.0 - blend_left_ / blend_s : 1.0;
      for (int k = 0; k < nq_; ++k)
        if (k < 3 || k >= 7) target[size_t(k)] = (1 - w) * old[size_t(k)] + w * target[size_t(k)];
      double q[4];
      nlerp(old.data() + 3, target.data() + 3, w, q);
      for (int k = 0; k < 4; ++k) target[size_t(3 + k)] = q[k];
    }
    pose_ = target;
    // At its end a looping clip starts again from where the puppet stands (blended, so the loop
    // has no seam); a one-shot move hands back to the guard.
    if (now_.time * c.fps >= c.frame_count() - 1) {
      if (c.loop) {
        ++counter_;
        const int next = find_clip(current_command_);
        start(next >= 0 ? next : now_.clip, pose_.data());
      } else if (current_command_ != "guard") {
        const int guard = find_clip("guard");
        if (guard >= 0) {
          current_command_ = "guard";
          start(guard, pose_.data());
        }
      }
    }
  }
}

void Puppet::advance(double p_dt, double* r_qpos, double* r_qvel) {
  step(p_dt);
  for (int k = 0; k < nq_; ++k) r_qpos[k] = pose_[size_t(k)];
  // Velocities consistent with MuJoCo's free joint: world linear, local angular.
  const double inv = p_dt > 0 ? 1.0 / p_dt : 0.0;
  for (int k = 0; k < 3; ++k) r_qvel[k] = (pose_[size_t(k)] - last_pose_[size_t(k)]) * inv;
  double w[3];
  mju_subQuat(w, pose_.data() + 3, last_pose_.data() + 3);
  for (int k = 0; k < 3; ++k) r_qvel[3 + k] = w[k] * inv;
  for (int k = 7; k < nq_; ++k) r_qvel[k - 1] = (pose_[size_t(k)] - last_pose_[size_t(k)]) * inv;
}

void Puppet::peek(double p_ahead_s, double p_step_s, double* r_qpos) const {
  peek_frames(std::vector<double>{p_ahead_s}, p_step_s, r_qpos);
}

void Puppet::peek_frames(const std::vector<double>& p_ahead_s, double p_step_s, double* r_frames) const {
  // The copy shares the clips; it walks the times in increasing order on the p_step_s grid, and a
  // time between grid points takes its last, shorter step on a copy of its own.
  std::vector<size_t> order(p_ahead_s.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p_ahead_s[a] < p_ahead_s[b]; });
  Puppet ahead(*this);
  long done = 0;  // whole steps taken by the copy
  for (size_t i : order) {
    const double t = std::max(0.0, p_ahead_s[i]);
    const long whole = p_step_s > 0 ? long(std::floor(t / p_step_s + 1e-9)) : 0;
    for (; done < whole; ++done) ahead.step(p_step_s);
    const double rest = t - double(whole) * p_step_s;
    double* out = r_frames + i * size_t(nq_);
    if (rest > 1e-9 * std::max(p_step_s, 1e-6)) {
      Puppet last(ahead);
      last.step(rest);
      std::copy(last.pose_.begin(), last.pose_.end(), out);
    } else {
      std::copy(ahead.pose_.begin(), ahead.pose_.end(), out);
    }
  }
}

bool Puppet::hold_within(const double* p_xy, double p_max_m) {
  const double dx = pose_[0] - p_xy[0], dy = pose_[1] - p_xy[1];
  const double gap = std::hypot(dx, dy);
  if (gap <= p_max_m) return false;
  const double sx = dx * (gap - p_max_m) / gap, sy = dy * (gap - p_max_m) / gap;
  for (Playing* p : {&now_, &before_}) {
    p->anchor_xy[0] -= sx;
    p->anchor_xy[1] -= sy;
  }
  for (std::vector<double>* pose : {&pose_, &last_pose_, &start_pose_}) {
    if (pose->empty()) continue;
    (*pose)[0] -= sx;
    (*pose)[1] -= sy;
  }
  return true;
}

double Puppet::facing() const {
  if (now_.clip < 0) return heading(pose_.data() + 3);
  return std::remainder(now_.anchor_yaw + heading((*clips_)[size_t(now_.clip)].frames.data() + 3), 2 * M_PI);
}

}  // namespace aip
