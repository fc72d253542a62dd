// The fixed-size Eigen types of the public headers, stored unaligned. Eigen aligns a fixed-size
// type whose size is a multiple of 16 bytes (Isometry3d, Vector4d, ...) to the widest vector
// unit its translation unit is compiled for: 16 bytes with SSE, 32 with AVX, 64 with AVX-512.
// A struct that holds one then has another size and layout, and a std::vector of them another
// allocation (aligned new and delete), in code built with other flags than the core: a package
// built with -march=native that destroyed a World of the core corrupted the heap. With
// Eigen::DontAlign the layout is the same under every flag (test_abi.cpp checks it); Eigen
// reads and writes them with unaligned loads, and they convert implicitly to and from the
// aligned types for arithmetic.
// The same holds for the heap blocks of the dynamic ones: Eigen allocates an aligned dynamic
// matrix with malloc where malloc's 16 bytes are alignment enough (SSE), and by hand, 32 or 64
// bytes past a malloc'd block, under AVX or AVX-512. A Model or State copied or resized in code
// built with -march=native and freed by the core (or the other way round) freed the wrong
// pointer ("double free or corruption" in World::~World: test/downstream's package built so).
// The core's 3 x N arrays are therefore Matrix3Xd of this namespace: Eigen's layout with
// DontAlign, always malloc and free, whatever the flags (test_abi.cpp frees across them).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mass_spring_sim {

// A rigid transform (rotation and translation) as a 4 x 4 matrix, column-major.
using Pose3d = Eigen::Transform<double, 3, Eigen::Isometry, Eigen::DontAlign>;
using Vector4dUnaligned = Eigen::Matrix<double, 4, 1, Eigen::DontAlign>;
using Vector2dUnaligned = Eigen::Matrix<double, 2, 1, Eigen::DontAlign>;
// 3 x N (positions, velocities, forces: a column a node). Converts to and from Eigen::Matrix3Xd.
using Matrix3Xd = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::DontAlign>;

}  // namespace mass_spring_sim
