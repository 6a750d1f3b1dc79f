#include "planners/astar/astar_planner.h"

#include <array>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <sstream>
#include <unordered_map>
#include <utility>
#include <vector>

#include <boost/graph/astar_search.hpp>
#include <boost/graph/graph_traits.hpp>
#include <boost/property_map/property_map.hpp>
#include <boost/property_map/vector_property_map.hpp>

#include "core/control/time_parameterization.h"

namespace backhoe {
namespace lattice {

using Cell = std::array<int32_t, 4>;

struct Edge {
  std::size_t source = 0;
  std::size_t target = 0;
  bool operator==(const Edge& o) const { return source == o.source && target == o.target; }
  bool operator!=(const Edge& o) const { return !(*this == o); }
};

// The implicit lattice: vertices are dense indices into a table of cells, created on demand.
// out_edges() fills a buffer owned by the graph; Boost's breadth-first visit walks one vertex's
// edges before asking for the next, so one buffer is enough.
class Graph {
 public:
  Graph(const Eigen::Vector4d& origin, const Eigen::Vector4d& step, const Eigen::Vector4d& lo,
        const Eigen::Vector4d& hi, bool full)
      : origin_(origin), step_(step) {
    for (int j = 0; j < 4; ++j) {
      // Cells whose coordinate stays inside [lo, hi].
      min_(j) = static_cast<int32_t>(std::ceil((lo(j) - origin(j)) / step(j) - 1e-9));
      max_(j) = static_cast<int32_t>(std::floor((hi(j) - origin(j)) / step(j) + 1e-9));
    }
    for (int code = 0; code < 81; ++code) {
      Cell d{code % 3 - 1, (code / 3) % 3 - 1, (code / 9) % 3 - 1, (code / 27) % 3 - 1};
      const int nonzero = (d[0] != 0) + (d[1] != 0) + (d[2] != 0) + (d[3] != 0);
      if (nonzero == 0 || (!full && nonzero != 1)) continue;
      moves_.push_back(d);
    }
    vertex(Cell{0, 0, 0, 0});
  }

  std::size_t vertex(const Cell& c) const {
    const uint64_t key = pack(c);
    const auto it = index_.find(key);
    if (it != index_.end()) return it->second;
    cells_.push_back(c);
    index_.emplace(key, cells_.size() - 1);
    return cells_.size() - 1;
  }
  const Cell& cell(std::size_t v) const { return cells_[v]; }
  std::size_t size() const { return cells_.size(); }
  Eigen::Vector4d coordinates(std::size_t v) const {
    const Cell& c = cells_[v];
    return origin_ + Eigen::Vector4d(c[0], c[1], c[2], c[3]).cwiseProduct(step_);
  }
  const std::vector<Edge>& out_edges(std::size_t u) const {
    buffer_.clear();
    const Cell c = cells_[u];  // copy: vertex() may grow the table
    for (const Cell& d : moves_) {
      Cell n{c[0] + d[0], c[1] + d[1], c[2] + d[2], c[3] + d[3]};
      bool inside = true;
      for (int j = 0; j < 4; ++j) inside = inside && n[j] >= min_(j) && n[j] <= max_(j);
      if (inside) buffer_.push_back({u, vertex(n)});
    }
    return buffer_;
  }

 private:
  static uint64_t pack(const Cell& c) {
    uint64_t key = 0;
    for (int j = 0; j < 4; ++j) key = (key << 16) | static_cast<uint16_t>(c[j] + 32768);
    return key;
  }
  Eigen::Vector4d origin_, step_;
  Eigen::Matrix<int32_t, 4, 1> min_, max_;
  std::vector<Cell> moves_;
  mutable std::vector<Cell> cells_;
  mutable std::unordered_map<uint64_t, std::size_t> index_;
  mutable std::vector<Edge> buffer_;
};

}  // namespace lattice
}  // namespace backhoe

namespace boost {
template <>
struct graph_traits<backhoe::lattice::Graph> {
  using vertex_descriptor = std::size_t;
  using edge_descriptor = backhoe::lattice::Edge;
  using directed_category = directed_tag;
  using edge_parallel_category = disallow_parallel_edge_tag;
  using traversal_category = incidence_graph_tag;
  using out_edge_iterator = std::vector<backhoe::lattice::Edge>::const_iterator;
  using degree_size_type = std::size_t;
  using vertices_size_type = std::size_t;
  using edges_size_type = std::size_t;
  static vertex_descriptor null_vertex() { return std::numeric_limits<std::size_t>::max(); }
};
}  // namespace boost

namespace backhoe {
namespace lattice {

inline std::pair<std::vector<Edge>::const_iterator, std::vector<Edge>::const_iterator> out_edges(
    std::size_t u, const Graph& g) {
  const std::vector<Edge>& edges = g.out_edges(u);
  return {edges.begin(), edges.end()};
}
inline std::size_t out_degree(std::size_t u, const Graph& g) { return g.out_edges(u).size(); }
inline std::size_t source(const Edge& e, const Graph&) { return e.source; }
inline std::size_t target(const Edge& e, const Graph&) { return e.target; }

// A property map over dense vertex indices that grows on access, filled with a default value
// (Boost's vector_property_map fills with T(), but distances must start at infinity).
template <typename T>
struct GrowingMap {
  using key_type = std::size_t;
  using value_type = T;
  using reference = T&;
  using category = boost::lvalue_property_map_tag;
  std::shared_ptr<std::vector<T>> data = std::make_shared<std::vector<T>>();
  T fill{};
  T& operator[](std::size_t k) const {
    if (k >= data->size()) data->resize(k + 1, fill);
    return (*data)[k];
  }
};
template <typename T>
T get(const GrowingMap<T>& m, std::size_t k) {
  return m[k];
}
template <typename T>
void put(const GrowingMap<T>& m, std::size_t k, const T& v) {
  m[k] = v;
}

}  // namespace lattice

namespace {

using Clock = std::chrono::steady_clock;

struct Found {
  std::size_t vertex;
};
struct OutOfTime {};

// Linear chart: joint space, or (swing, boom, stick, psi) with the bucket derived.
struct Chart {
  bool psi = false;
  Eigen::Vector4d c = Eigen::Vector4d::Zero();
  double offset = 0.0;
  Eigen::Vector4d to_q(const Eigen::Vector4d& y) const {
    if (!psi) return y;
    Eigen::Vector4d q = y;
    q(3) = (y(3) - offset - c(0) * y(0) - c(1) * y(1) - c(2) * y(2)) / c(3);
    return q;
  }
  Eigen::Vector4d to_y(const Eigen::Vector4d& q) const {
    if (!psi) return q;
    Eigen::Vector4d y = q;
    y(3) = offset + c.dot(q);
    return y;
  }
};

// Everything the search asks of the world, with caches so each state and segment is checked once.
// Lazy (Bohlin and Kavraki's lazy evaluation applied to A*, as in Cohen, Phillips and
// Likhachev's "Planning single-arm manipulations with n-arm robots", RSS 2014): the search
// weighs an edge by its length when its end vertex is valid (one cached state check per
// vertex, shared by the up to 80 edges into it); only the edges of a found path are checked
// as segments, and an invalid one is removed (infinite weight) before the search runs again.
struct Checker {
  const PlanningProblem* problem = nullptr;
  const lattice::Graph* graph = nullptr;
  Chart chart;
  Eigen::Vector4d inv_v = Eigen::Vector4d::Ones();  // 1 / velocity limit [s/rad]
  double resolution = 0.02;
  mutable std::unordered_map<std::size_t, bool> vertex_valid;
  mutable std::unordered_map<uint64_t, bool> edge_valid;

  Eigen::Vector4d q(std::size_t v) const { return chart.to_q(graph->coordinates(v)); }
  double metric(const Eigen::Vector4d& dq) const { return dq.cwiseProduct(inv_v).norm(); }
  static uint64_t key(std::size_t u, std::size_t v) {
    const std::size_t a = std::min(u, v), b = std::max(u, v);
    return (static_cast<uint64_t>(a) << 32) | static_cast<uint64_t>(b);
  }
  bool valid_vertex(std::size_t v) const {
    const auto it = vertex_valid.find(v);
    if (it != vertex_valid.end()) return it->second;
    const bool ok = problem->world.is_valid(q(v), problem->allow);
    vertex_valid.emplace(v, ok);
    return ok;
  }
  // The segment check of an edge (cached).
  bool valid_edge(std::size_t u, std::size_t v) const {
    const uint64_t k = key(u, v);
    const auto it = edge_valid.find(k);
    if (it != edge_valid.end()) return it->second;
    const bool ok = problem->world.is_motion_valid(q(u), q(v), resolution, problem->allow);
    edge_valid.emplace(k, ok);
    return ok;
  }
  double weight(const lattice::Edge& e) const {
    const auto it = edge_valid.find(key(e.source, e.target));
    if ((it != edge_valid.end() && !it->second) || !valid_vertex(e.target)) {
      return std::numeric_limits<double>::infinity();
    }
    return metric(q(e.target) - q(e.source));
  }
};

struct WeightMap {
  using key_type = lattice::Edge;
  using value_type = double;
  using reference = double;
  using category = boost::readable_property_map_tag;
  const Checker* checker;
};
double get(const WeightMap& m, const lattice::Edge& e) { return m.checker->weight(e); }

class Heuristic : public boost::astar_heuristic<lattice::Graph, double> {
 public:
  Heuristic(const Checker* checker, const Eigen::Vector4d& goal_q)
      : checker_(checker), goal_q_(goal_q) {}
  double operator()(std::size_t v) const { return checker_->metric(goal_q_ - checker_->q(v)); }

 private:
  const Checker* checker_;
  Eigen::Vector4d goal_q_;
};

class Visitor : public boost::default_astar_visitor {
 public:
  Visitor(const Checker* checker, const Eigen::Vector4d& goal_y, const Eigen::Vector4d& step,
          const std::function<bool()>* out_of_time, uint64_t* expansions)
      : checker_(checker),
        goal_y_(goal_y),
        step_(step),
        out_of_time_(out_of_time),
        expansions_(expansions) {}
  void examine_vertex(std::size_t u, const lattice::Graph& g) {
    ++*expansions_;
    if ((*out_of_time_)()) throw OutOfTime{};
    const Eigen::Vector4d y = g.coordinates(u);
    if (((goal_y_ - y).cwiseAbs().array() <= step_.array() * (1.0 + 1e-9)).all()) {
      const PlanningProblem& p = *checker_->problem;
      if (p.world.is_motion_valid(checker_->chart.to_q(y), checker_->chart.to_q(goal_y_),
                                  checker_->resolution, p.allow)) {
        throw Found{u};
      }
    }
  }

 private:
  const Checker* checker_;
  Eigen::Vector4d goal_y_, step_;
  const std::function<bool()>* out_of_time_;
  uint64_t* expansions_;
};

std::string fmt(double v) {
  std::ostringstream os;
  os << std::setprecision(6) << v;
  return os.str();
}

double unwrap_near(double angle, double reference) {
  return angle + 2.0 * M_PI * std::round((reference - angle) / (2.0 * M_PI));
}

// The search chart of a problem and the lattice bounds: joints, or (constrained, loaded, with a
// bucket-angle band) psi in place of the bucket joint, bounded by the band. A goal outside the
// band is moved to the band's nearest psi when that stays within the goal's tolerance. Returns
// the failure when the start or the goal cannot be in the band.
std::optional<PlanResult> make_chart(const PlanningProblem& problem, const SolveClock& clock,
                                     bool constrained, Chart* chart_out, Eigen::Vector4d* lo_out,
                                     Eigen::Vector4d* hi_out, Eigen::Vector4d* goal_q_out) {
  const auto fail = [&](PlannerStatus status, std::string message) {
    return clock.fail(status, std::move(message));
  };
  const Backhoe& robot = problem.robot;
  const Eigen::Vector4d& q0 = problem.start.q;
  Chart& chart = *chart_out;
  Eigen::Vector4d &lo = *lo_out, &hi = *hi_out, &goal_q = *goal_q_out;
  chart.c = robot.psi_coefficients();
  chart.offset = robot.psi_offset();
  for (int j = 0; j < kNumJoints; ++j) {
    lo(j) = robot.limits()[j].lower_rad;
    hi(j) = robot.limits()[j].upper_rad;
  }
  if (constrained && problem.loaded && problem.constraints.bucket_angle) {
    const double psi0 = chart.offset + chart.c.dot(q0);
    const BucketAngleBand& band = *problem.constraints.bucket_angle;
    const double ref = unwrap_near(band.psi_ref_rad, psi0);
    chart.psi = true;
    lo(3) = ref - band.tolerance_rad;
    hi(3) = ref + band.tolerance_rad;
    if (psi0 < lo(3) - 1e-9 || psi0 > hi(3) + 1e-9) {
      return fail(PlannerStatus::kInvalidStart, "start: psi " + fmt(psi0) +
                                                    " rad is outside the bucket-angle band [" +
                                                    fmt(lo(3)) + ", " + fmt(hi(3)) + "] rad");
    }
    const double goal_psi = unwrap_near(chart.offset + chart.c.dot(goal_q), ref);
    if (goal_psi < lo(3) - 1e-9 || goal_psi > hi(3) + 1e-9) {
      TaskPose pose = problem.goal.pose;
      const double clamped = std::clamp(unwrap_near(pose.psi, ref), lo(3), hi(3));
      pose.psi = clamped;
      const IkResult ik = robot.inverse_kinematics(pose, q0);
      if (std::abs(clamped - unwrap_near(problem.goal.pose.psi, ref)) >
              problem.goal.psi_tolerance_rad ||
          !ik.ok() || !problem.world.is_valid(ik.q, problem.allow)) {
        return fail(PlannerStatus::kInvalidGoal,
                    "goal: no valid configuration with psi inside the bucket-angle band [" +
                        fmt(lo(3)) + ", " + fmt(hi(3)) + "] rad reaches the goal");
      }
      goal_q = ik.q;
    }
  }
  return std::nullopt;
}

// Greedy shortcutting: from each kept way-point jump to the farthest one reachable in a straight
// valid motion (checked at `resolution`), until `out_of_time`.
std::vector<Eigen::Vector4d> shortcut(const PlanningProblem& problem,
                                      const std::vector<Eigen::Vector4d>& qs, double resolution,
                                      const std::function<bool()>& out_of_time) {
  std::vector<Eigen::Vector4d> kept{qs.front()};
  size_t i = 0;
  while (i + 1 < qs.size()) {
    size_t next = i + 1;
    for (size_t j = qs.size() - 1; j > i + 1; --j) {
      if (out_of_time()) break;
      if (problem.world.is_motion_valid(qs[i], qs[j], resolution, problem.allow)) {
        next = j;
        break;
      }
    }
    kept.push_back(qs[next]);
    i = next;
  }
  return kept;
}

}  // namespace

AstarPlanner::AstarPlanner(bool constrained) : constrained_(constrained) {
  params_.declare_double("resolution_swing", &settings_.resolution_swing_rad, 1e-3, 1.0,
                         "lattice step of the swing joint [rad]");
  params_.declare_double("resolution_boom", &settings_.resolution_boom_rad, 1e-3, 1.0,
                         "lattice step of the boom joint [rad]");
  params_.declare_double("resolution_stick", &settings_.resolution_stick_rad, 1e-3, 1.0,
                         "lattice step of the stick joint [rad]");
  params_.declare_double("resolution_bucket", &settings_.resolution_bucket_rad, 1e-3, 1.0,
                         constrained ? "lattice step of the bucket joint, or of psi while the "
                                       "bucket-angle band applies [rad]"
                                     : "lattice step of the bucket joint [rad]");
  params_.declare_enum("connectivity", &settings_.connectivity, {"full", "axis"},
                       "lattice neighbours: full (3^4 - 1) or axis (2 x 4)");
  params_.declare_double("check_resolution", &settings_.check_resolution_rad, 1e-4, 0.5,
                         "largest joint step between collision checks on an edge [rad]");
  params_.declare_bool("shortcut", &settings_.shortcut,
                       "greedily replace lattice corners by straight valid segments");
  declare_timing_params(&params_, &settings_.acceleration_limit_rad_s2, &settings_.velocity_scale,
                        &settings_.sample_dt_s);
  declare_via_points_param(&params_, &settings_.via_points);
}

PlanResult AstarPlanner::solve(const PlanningProblem& problem) {
  const SolveClock clock(problem);
  const auto finish = [&](PlanResult r) { return clock.finish(std::move(r)); };
  const auto fail = [&](PlannerStatus status, std::string message) {
    return clock.fail(status, std::move(message));
  };
  last_path_.clear();
  last_cost_ = 0.0;
  Eigen::Vector4d goal_q;
  if (auto bad = clock.check_problem(&goal_q)) return std::move(*bad);
  const Backhoe& robot = problem.robot;
  const Eigen::Vector4d& q0 = problem.start.q;

  Chart chart;
  Eigen::Vector4d lo, hi;
  if (auto bad = make_chart(problem, clock, constrained_, &chart, &lo, &hi, &goal_q)) {
    return std::move(*bad);
  }
  const Eigen::Vector4d step(settings_.resolution_swing_rad, settings_.resolution_boom_rad,
                             settings_.resolution_stick_rad, settings_.resolution_bucket_rad);
  const Eigen::Vector4d y0 = chart.to_y(q0), goal_y = chart.to_y(goal_q);
  lattice::Graph graph(y0, step, lo, hi, settings_.connectivity == "full");

  Checker checker;
  checker.problem = &problem;
  checker.graph = &graph;
  checker.chart = chart;
  for (int j = 0; j < kNumJoints; ++j) checker.inv_v(j) = 1.0 / robot.limits()[j].velocity_rad_s;
  checker.resolution = settings_.check_resolution_rad;

  lattice::GrowingMap<std::size_t> predecessor;
  lattice::GrowingMap<double> cost, distance;
  const Heuristic heuristic(&checker, goal_q);
  uint64_t expansions = 0, searches = 0;
  const std::function<bool()> out_of_time = [&] { return clock.exhausted(); };
  const Visitor visitor(&checker, goal_y, step, &out_of_time, &expansions);

  std::size_t reached = boost::graph_traits<lattice::Graph>::null_vertex();
  // Search, check the found path's edges, remove the first invalid one, search again.
  for (bool path_valid = false; !path_valid;) {
    ++searches;
    predecessor = {};
    cost = {};
    distance = {};
    cost.fill = distance.fill = std::numeric_limits<double>::infinity();
    lattice::GrowingMap<boost::default_color_type> color;
    color.fill = boost::white_color;
    put(distance, 0, 0.0);
    put(predecessor, 0, std::size_t{0});
    put(cost, 0, heuristic(0));
    reached = boost::graph_traits<lattice::Graph>::null_vertex();
    try {
      boost::astar_search_no_init(
          graph, std::size_t{0}, heuristic, visitor, predecessor, cost, distance,
          WeightMap{&checker}, color, boost::identity_property_map(), std::less<double>(),
          boost::closed_plus<double>(), std::numeric_limits<double>::infinity(), 0.0);
    } catch (const Found& found) {
      reached = found.vertex;
    } catch (const OutOfTime&) {
      PlanResult r =
          fail(PlannerStatus::kTimeout,
               "no path within " + clock.exhausted_limit() + " (" + std::to_string(expansions) +
                   " lattice vertices expanded in " + std::to_string(searches) + " searches)");
      r.stats.graph_states = graph.size();
      r.stats.iterations = expansions;
      return r;
    }
    if (reached == boost::graph_traits<lattice::Graph>::null_vertex()) {
      PlanResult r = fail(PlannerStatus::kNoSolution,
                          "the lattice component of the start holds no vertex that connects to "
                          "the goal (" +
                              std::to_string(graph.size()) + " vertices reached)");
      r.stats.graph_states = graph.size();
      r.stats.iterations = expansions;
      return r;
    }
    path_valid = true;
    for (std::size_t v = reached; v != 0 && path_valid; v = get(predecessor, v)) {
      path_valid = checker.valid_edge(get(predecessor, v), v);
    }
  }

  // Lattice path start -> reached, then the last segment to the exact goal.
  std::vector<Eigen::Vector4d> ys{goal_y};
  for (std::size_t v = reached;; v = get(predecessor, v)) {
    ys.push_back(graph.coordinates(v));
    if (v == 0) break;
  }
  std::reverse(ys.begin(), ys.end());
  ys.front() = y0;
  std::vector<Eigen::Vector4d> qs;
  for (const Eigen::Vector4d& y : ys) qs.push_back(chart.to_q(y));
  qs.front() = q0;
  qs.back() = goal_q;
  last_path_ = qs;
  last_cost_ = get(distance, reached) + checker.metric(qs.back() - chart.to_q(ys[ys.size() - 2]));

  if (settings_.shortcut && qs.size() > 2) {
    qs = shortcut(problem, qs, settings_.check_resolution_rad, out_of_time);
  }

  TimeParameterizationSettings timing;
  timing.acceleration_limit_rad_s2 = settings_.acceleration_limit_rad_s2;
  timing.velocity_scale = settings_.velocity_scale;
  timing.sample_dt_s = settings_.sample_dt_s;
  PlanResult result;
  result.path = time_parameterize(qs, robot, timing);
  result.status = PlannerStatus::kExactSolution;
  result.stats.graph_states = graph.size();
  result.stats.iterations = expansions;
  result.message = "lattice cost " + fmt(last_cost_) + " s over " +
                   std::to_string(last_path_.size()) + " way-points, " + std::to_string(qs.size()) +
                   " after shortcutting";
  return finish(std::move(result));
}

}  // namespace backhoe
