#include "core/collision/sphere_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace backhoe {
namespace {

// Distance from the z axis to the nearest point of the rectangle [lo, lo + size] in x, y.
double axis_distance(const Eigen::Vector3d& lo, const Eigen::Vector3d& size) {
  const double dx = std::max({lo.x(), 0.0, -(lo.x() + size.x())});
  const double dy = std::max({lo.y(), 0.0, -(lo.y() + size.y())});
  return std::hypot(dx, dy);
}

// Rounding to float must not shrink a sphere: pad by a float ulp-scale margin.
constexpr double kFloatPad = 1e-5;

struct Builder {
  const LinkShape* shape = nullptr;
  bool cylinder = false;
  double max_leaf = 0.1;
  int shape_index = 0;
  SphereModel* model = nullptr;

  int push(const Eigen::Vector3d& c_L, double radius, bool inside) {
    model->inside.push_back(inside ? 1 : 0);
    model->x.push_back(static_cast<float>(c_L.x()));
    model->y.push_back(static_cast<float>(c_L.y()));
    model->z.push_back(static_cast<float>(c_L.z()));
    model->r.push_back(static_cast<float>(radius + kFloatPad));
    model->skip.push_back(static_cast<int>(model->r.size()));
    model->node_shape.push_back(shape_index);
    return static_cast<int>(model->r.size()) - 1;
  }

  // The cell [lo, lo + size] in the shape frame, and its subtree; `radius` < 0 means the
  // cell's circumscribed sphere.
  void cell(const Eigen::Vector3d& lo, const Eigen::Vector3d& size, double radius) {
    if (cylinder && axis_distance(lo, size) > shape->size.x()) return;
    const Eigen::Vector3d c_S = lo + 0.5 * size;
    const Eigen::Vector3d c_L = shape->X_LS * c_S;
    // A box cell's centre is in the box; a cylinder's bounding-box cell's may be outside it.
    const bool inside = !cylinder || std::hypot(c_S.x(), c_S.y()) <= shape->size.x();
    const int node = push(c_L, radius >= 0.0 ? radius : 0.5 * size.norm(), inside);
    int axis = 0;
    size.maxCoeff(&axis);
    if (size(axis) > max_leaf) {
      Eigen::Vector3d half = size;
      half(axis) *= 0.5;
      Eigen::Vector3d upper = lo;
      upper(axis) += half(axis);
      cell(lo, half, -1.0);
      cell(upper, half, -1.0);
    }
    model->skip[node] = static_cast<int>(model->r.size());
  }
};

}  // namespace

size_t SphereModel::num_leaves() const {
  size_t n = 0;
  for (size_t i = 0; i < r.size(); ++i) n += is_leaf(static_cast<int>(i)) ? 1 : 0;
  return n;
}

SphereModel make_sphere_model(const std::vector<LinkShape>& shapes,
                              const SphereModelOptions& options) {
  if (!(options.max_leaf_m > 0.0) || !std::isfinite(options.max_leaf_m)) {
    std::ostringstream os;
    os << "make_sphere_model: sphere bound " << options.max_leaf_m
       << " m, expected a positive length";
    throw std::invalid_argument(os.str());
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
    SphereModel::Shape entry;
    entry.link = shape.link;
    entry.root = static_cast<int>(model.r.size());
    const int shape_index = static_cast<int>(model.shapes.size());
    Builder builder{&shape, shape.type == LinkShape::Type::kCylinder, options.max_leaf_m,
                    shape_index, &model};
    if (shape.type == LinkShape::Type::kSphere) {
      builder.push(shape.X_LS.translation(), shape.size.x(), true);
    } else {
      // The root of a cylinder is its own circumscribed sphere (tighter than its box's).
      const double root_radius = shape.type == LinkShape::Type::kCylinder
                                     ? std::hypot(shape.size.x(), 0.5 * shape.size.y())
                                     : -1.0;
      builder.cell(-0.5 * size, size, root_radius);
    }
    entry.end = static_cast<int>(model.r.size());
    model.shapes.push_back(entry);
  }
  return model;
}

}  // namespace backhoe
