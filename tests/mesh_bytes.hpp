// Byte-for-byte comparison of two meshes' arrays, for tests that two paths (a plain scan and an
// octree query, one thread count and another) give the same mesh.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "saddle/mesh.hpp"

namespace saddle::test {

inline void expect_same_bytes(const Mesh& a, const Mesh& b, const std::string& what) {
  auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() && (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0);
  };
  EXPECT_TRUE(same(a.positions, b.positions)) << what << ": positions";
  EXPECT_TRUE(same(a.normals, b.normals)) << what << ": normals";
  EXPECT_TRUE(same(a.values, b.values)) << what << ": values";
  EXPECT_TRUE(same(a.triangles, b.triangles)) << what << ": triangles";
}

}  // namespace saddle::test
