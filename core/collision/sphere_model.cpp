#include "core/collision/sphere_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace backhoe {
namespace {

// Cells of an axis-aligned box of full extents `size` centred at the shape origin, split in at
// most `max_edge` per axis; calls visit(centre_S, half_extents) for every cell.
template <typename Visit>
void for_each_cell(const Eigen::Vector3d& lo, const Eigen::Vector3d& size, double max_edge,
                   Visit&& visit) {
  Eigen::Vector3i n;
  for (int k = 0; k < 3; ++k) n(k) = std::max(1, static_cast<int>(std::ceil(size(k) / max_edge)));
  const Eigen::Vector3d cell = size.cwiseQuotient(n.cast<double>());
  for (int i = 0; i < n.x(); ++i) {
    for (int j = 0; j < n.y(); ++j) {
      for (int k = 0; k < n.z(); ++k) {
        const Eigen::Vector3d cell_lo = lo + Eigen::Vector3d(i, j, k).cwiseProduct(cell);
        visit(cell_lo, cell);
      }
    }
  }
}

// Distance from the z axis to the nearest point of the rectangle [lo, lo + size] in x, y.
double axis_distance(const Eigen::Vector3d& lo, const Eigen::Vector3d& size) {
  const double dx = std::max({lo.x(), 0.0, -(lo.x() + size.x())});
  const double dy = std::max({lo.y(), 0.0, -(lo.y() + size.y())});
  return std::hypot(dx, dy);
}

}  // namespace

SphereModel make_sphere_model(const std::vector<LinkShape>& shapes,
                              const SphereModelOptions& options) {
  for (double v : {options.max_leaf_m, options.max_block_m}) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      std::ostringstream os;
      os << "make_sphere_model: sphere bound " << v << " m, expected a positive length";
      throw std::invalid_argument(os.str());
    }
  }
  SphereModel model;
  for (const LinkShape& shape : shapes) {
    Eigen::Vector3d size = shape.size;
    switch (shape.type) {
      case LinkShape::Type::kBox:
        size = shape.size;
        break;
      case LinkShape::Type::kCylinder:
        size = Eigen::Vector3d(2 * shape.size.x(), 2 * shape.size.x(), shape.size.y());
        break;
      case LinkShape::Type::kSphere:
        size = Eigen::Vector3d::Constant(2 * shape.size.x());
        break;
    }
    if (!(size.minCoeff() > 0.0) || !size.allFinite()) {
      throw std::invalid_argument("make_sphere_model: shape '" + shape.name +
                                  "' has a non-positive size");
    }
    const Eigen::Isometry3d& X_LS = shape.X_LS;
    SphereModel::Node shape_node;
    shape_node.link = shape.link;
    shape_node.c_L = X_LS.translation().cast<float>();
    shape_node.first = static_cast<int>(model.blocks.size());
    double shape_radius = 0.5 * size.norm();
    if (shape.type == LinkShape::Type::kCylinder) {
      shape_radius = std::hypot(shape.size.x(), 0.5 * shape.size.y());
    } else if (shape.type == LinkShape::Type::kSphere) {
      shape_radius = shape.size.x();
    }
    // Rounding to float must not shrink a sphere: pad by a float ulp-scale margin.
    constexpr double kFloatPad = 1e-5;
    shape_node.radius = static_cast<float>(shape_radius + kFloatPad);
    const int shape_index = static_cast<int>(model.shapes.size());
    if (shape.type == LinkShape::Type::kSphere) {
      SphereModel::Node block = shape_node;
      block.first = static_cast<int>(model.r.size());
      block.count = 1;
      model.blocks.push_back(block);
      model.x.push_back(block.c_L.x());
      model.y.push_back(block.c_L.y());
      model.z.push_back(block.c_L.z());
      model.r.push_back(block.radius);
      model.leaf_shape.push_back(shape_index);
    } else {
      const bool cylinder = shape.type == LinkShape::Type::kCylinder;
      const double cyl_r = shape.size.x();
      for_each_cell(
          -0.5 * size, size, options.max_block_m,
          [&](const Eigen::Vector3d& block_lo, const Eigen::Vector3d& block_size) {
            if (cylinder && axis_distance(block_lo, block_size) > cyl_r) return;
            SphereModel::Node block;
            block.link = shape.link;
            block.c_L = (X_LS * (block_lo + 0.5 * block_size)).cast<float>();
            block.radius = static_cast<float>(0.5 * block_size.norm() + kFloatPad);
            block.first = static_cast<int>(model.r.size());
            for_each_cell(
                block_lo, block_size, options.max_leaf_m,
                [&](const Eigen::Vector3d& leaf_lo, const Eigen::Vector3d& leaf_size) {
                  if (cylinder && axis_distance(leaf_lo, leaf_size) > cyl_r) return;
                  const Eigen::Vector3d c = X_LS * (leaf_lo + 0.5 * leaf_size);
                  model.x.push_back(static_cast<float>(c.x()));
                  model.y.push_back(static_cast<float>(c.y()));
                  model.z.push_back(static_cast<float>(c.z()));
                  model.r.push_back(static_cast<float>(0.5 * leaf_size.norm() + kFloatPad));
                  model.leaf_shape.push_back(shape_index);
                });
            block.count = static_cast<int>(model.r.size()) - block.first;
            model.blocks.push_back(block);
          });
    }
    shape_node.count = static_cast<int>(model.blocks.size()) - shape_node.first;
    model.shapes.push_back(shape_node);
  }
  return model;
}

}  // namespace backhoe
