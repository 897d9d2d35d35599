// The one place where MuJoCo's frame (z up, metres, quaternions w-first) meets Godot's (y up).
//
// A MuJoCo world vector p maps to Godot as C p with C = [[1,0,0],[0,0,1],[0,-1,0]], a rotation
// of -90 degrees about x: MuJoCo's x stays x, its z (up) becomes Godot's y (up), its y becomes
// Godot's -z. Rotations map as C R C^T. Local geom frames use the same conversion, so a capsule
// along MuJoCo's local z lies along Godot's local y, which is how Godot's CapsuleMesh is built.
#pragma once

#include "gdx/types.h"

namespace aip::convert {

inline gdx::Vector3 position_to_godot(const double* p_mj) {
  return {float(p_mj[0]), float(p_mj[2]), float(-p_mj[1])};
}

// The inverse: a Godot position in MuJoCo's frame (r_mj: 3 values).
inline void position_from_godot(const gdx::Vector3& p_godot, double* r_mj) {
  r_mj[0] = p_godot.x;
  r_mj[1] = -p_godot.z;
  r_mj[2] = p_godot.y;
}

// p_mat: MuJoCo row-major 3x3 rotation (xmat, geom_xmat).
inline gdx::Basis rotation_to_godot(const double* p_mat) {
  static constexpr double C[3][3] = {{1, 0, 0}, {0, 0, 1}, {0, -1, 0}};
  gdx::Basis b;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double s = 0;
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) s += C[i][k] * p_mat[3 * k + l] * C[j][l];
      b.rows[i][j] = float(s);
    }
  return b;
}

inline gdx::Transform3D transform_to_godot(const double* p_pos, const double* p_mat) {
  return {rotation_to_godot(p_mat), position_to_godot(p_pos)};
}

// Extents of a box with MuJoCo half-sizes (x, y, z) as a Godot BoxMesh size in local axes.
inline gdx::Vector3 box_size_to_godot(const double* p_half) {
  return {float(2 * p_half[0]), float(2 * p_half[2]), float(2 * p_half[1])};
}

}  // namespace aip::convert
