#include "mujoco_world.h"

#include <cmath>
#include <mutex>
#include <utility>

namespace aip {

namespace {

std::mutex g_error_mutex;
std::string g_last_error;

void record_error(const char* p_message) {
  std::lock_guard<std::mutex> lock(g_error_mutex);
  g_last_error = p_message ? p_message : "unknown MuJoCo error";
}

void record_warning(const char* p_message) {
  // Warnings are also kept in mjData::warning; the text is kept for the next report.
  std::lock_guard<std::mutex> lock(g_error_mutex);
  if (g_last_error.empty()) g_last_error = std::string("warning: ") + (p_message ? p_message : "");
}

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = record_error;
    mju_user_warning = record_warning;
  });
}

std::string take_mujoco_error() {
  std::lock_guard<std::mutex> lock(g_error_mutex);
  std::string out;
  out.swap(g_last_error);
  return out;
}

World::World(mjModel* p_model, mjData* p_data) : model_(p_model), data_(p_data) { reset(); }

World::~World() {
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

std::unique_ptr<World> World::from_model(mjModel* p_model, const std::string& p_what, std::string* r_error) {
  mjData* data = mj_makeData(p_model);
  std::string err = take_mujoco_error();
  if (!data || !err.empty()) {
    if (data) mj_deleteData(data);
    mj_deleteModel(p_model);
    if (r_error) *r_error = p_what + ": could not allocate mjData: " + (err.empty() ? "out of memory" : err);
    return nullptr;
  }
  return std::unique_ptr<World>(new World(p_model, data));
}

std::unique_ptr<World> World::load_file(const std::string& p_path, std::string* r_error) {
  install_mujoco_handlers();
  take_mujoco_error();
  char err[1024] = {0};
  mjModel* model = mj_loadXML(p_path.c_str(), nullptr, err, sizeof(err));
  if (!model) {
    std::string inner = take_mujoco_error();
    if (r_error) *r_error = "cannot load MJCF '" + p_path + "': " + (err[0] ? std::string(err) : inner);
    return nullptr;
  }
  return from_model(model, "MJCF '" + p_path + "'", r_error);
}

std::unique_ptr<World> World::load_string(const std::string& p_xml, std::string* r_error) {
  install_mujoco_handlers();
  take_mujoco_error();
  char err[1024] = {0};
  mjSpec* spec = mj_parseXMLString(p_xml.c_str(), nullptr, err, sizeof(err));
  if (!spec) {
    if (r_error) *r_error = std::string("cannot parse MJCF string: ") + err;
    return nullptr;
  }
  mjModel* model = mj_compile(spec, nullptr);
  if (!model) {
    std::string msg = mjs_getError(spec);
    mj_deleteSpec(spec);
    if (r_error) *r_error = "cannot compile MJCF string: " + msg;
    return nullptr;
  }
  mj_deleteSpec(spec);
  return from_model(model, "MJCF string", r_error);
}

// MuJoCo's messages span lines ("XML Error: ...\nElement 'geom', line 3\n"): joined with "; ".
static std::string one_line(const std::string& p_text) {
  std::string out;
  for (char c : p_text) {
    if (c == '\n') {
      if (!out.empty() && out.back() != ' ') out += out.back() == ':' ? " " : "; ";
    } else {
      out += c;
    }
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == ';')) out.pop_back();
  return out;
}

// The first file a parsed model names besides itself ("" when none), with what names it.
static std::string first_named_file(const mjSpec* p_spec) {
  auto named = [](const mjString* p_file) { return p_file && mjs_getString(p_file)[0] != '\0'; };
  const std::pair<mjtObj, const char*> kinds[] = {
      {mjOBJ_MESH, "mesh"}, {mjOBJ_TEXTURE, "texture"}, {mjOBJ_HFIELD, "height field"}, {mjOBJ_SKIN, "skin"}};
  for (const auto& [type, kind] : kinds) {
    for (mjsElement* e = mjs_firstElement(p_spec, type); e; e = mjs_nextElement(p_spec, e)) {
      const mjString* file = nullptr;
      if (mjsMesh* m = mjs_asMesh(e)) file = m->file;
      if (mjsHField* h = mjs_asHField(e)) file = h->file;
      if (mjsSkin* k = mjs_asSkin(e)) file = k->file;
      std::string cube;
      if (mjsTexture* t = mjs_asTexture(e)) {
        file = t->file;
        for (int i = 0; i < 6 && !named(file); ++i)
          if (const char* side = mjs_getInStringVec(t->cubefiles, i); side && side[0]) cube = side;
      }
      const std::string name = mjs_getString(mjs_getName(e));
      const std::string path = named(file) ? mjs_getString(file) : cube;
      if (!path.empty()) return "'" + path + "' (" + kind + " '" + name + "')";
    }
  }
  return "";
}

std::unique_ptr<World> World::load_buffer(const std::string& p_name, const std::string& p_xml, std::string* r_error) {
  install_mujoco_handlers();
  take_mujoco_error();
  auto fail = [&](const std::string& p_why) -> std::unique_ptr<World> {
    if (r_error) *r_error = "cannot load MJCF '" + p_name + "': " + one_line(p_why);
    return nullptr;
  };
  const char* kOneFile = "; a model read through Godot's file API must be one self-contained file";
  if (p_xml.find("<include") != std::string::npos) return fail(std::string("it includes another file (<include>)") + kOneFile);
  // The VFS holds the text under a fixed plain name; messages use p_name.
  const char* kVfsName = "model.xml";
  mjVFS vfs;
  mj_defaultVFS(&vfs);
  if (mj_addBufferVFS(&vfs, kVfsName, p_xml.data(), int(p_xml.size())) != 0) {
    mj_deleteVFS(&vfs);
    return fail("MuJoCo's VFS refused the " + std::to_string(p_xml.size()) + " bytes");
  }
  char err[1024] = {0};
  mjSpec* spec = mj_parseXML(kVfsName, &vfs, err, sizeof(err));
  if (!spec) {
    mj_deleteVFS(&vfs);
    const std::string inner = take_mujoco_error();
    return fail(err[0] ? std::string(err) : inner);
  }
  const std::string file = first_named_file(spec);
  mjModel* model = file.empty() ? mj_compile(spec, &vfs) : nullptr;
  const std::string compile_error = model || !file.empty() ? "" : mjs_getError(spec);
  mj_deleteSpec(spec);
  mj_deleteVFS(&vfs);
  if (!file.empty()) return fail("it names the file " + file + kOneFile);
  if (!model) return fail(compile_error);
  return from_model(model, "MJCF '" + p_name + "'", r_error);
}

void World::reset() {
  if (model_->nkey > 0) {
    mj_resetDataKeyframe(model_, data_, 0);
  } else {
    mj_resetData(model_, data_);
  }
  mj_forward(model_, data_);
}

void World::forward_kinematics() { mj_kinematics(model_, data_); }

bool World::state_is_finite() const {
  for (int i = 0; i < model_->nq; ++i)
    if (!std::isfinite(data_->qpos[i])) return false;
  for (int i = 0; i < model_->nv; ++i)
    if (!std::isfinite(data_->qvel[i])) return false;
  return true;
}

bool World::step(int p_substeps, std::string* r_error) {
  // MuJoCo resets the data itself on a bad qpos/qvel/qacc and warns: count those as divergence.
  const int unstable[] = {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC};
  int warnings_before = 0;
  for (int w : unstable) warnings_before += data_->warning[w].number;
  for (int i = 0; i < p_substeps; ++i) mj_step(model_, data_);
  // Positions of bodies and geoms for the state we just reached (mj_step leaves them one step old).
  mj_kinematics(model_, data_);

  std::string reason;
  std::string mj_error = take_mujoco_error();
  if (!mj_error.empty() && mj_error.rfind("warning: ", 0) != 0) {
    reason = "MuJoCo error: " + mj_error;
  } else if (!state_is_finite()) {
    reason = "non-finite qpos or qvel";
  } else {
    int warnings_after = 0;
    for (int w : unstable) warnings_after += data_->warning[w].number;
    if (warnings_after != warnings_before) reason = "MuJoCo found a bad qpos, qvel or qacc" + (mj_error.empty() ? "" : " (" + mj_error.substr(9) + ")");
  }
  for (int i = 0; reason.empty() && i < model_->nv; ++i)
    if (std::fabs(data_->qvel[i]) > max_speed) reason = "generalized speed above " + std::to_string(max_speed);
  if (reason.empty()) return true;
  ++divergences_;
  reset();
  if (r_error) *r_error = "simulation diverged (" + reason + "); reset to the initial state";
  return false;
}

int World::body_id(const std::string& p_name) const { return mj_name2id(model_, mjOBJ_BODY, p_name.c_str()); }

std::string World::body_name(int p_id) const {
  const char* n = (p_id >= 0 && p_id < model_->nbody) ? mj_id2name(model_, mjOBJ_BODY, p_id) : nullptr;
  return n ? n : "";
}

std::string World::geom_name(int p_id) const {
  const char* n = (p_id >= 0 && p_id < model_->ngeom) ? mj_id2name(model_, mjOBJ_GEOM, p_id) : nullptr;
  return n ? n : "";
}

}  // namespace aip
