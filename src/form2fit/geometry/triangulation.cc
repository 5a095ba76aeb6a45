#include "form2fit/geometry/triangulation.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <utility>

#include "form2fit/geometry/polygon_detail.h"

namespace form2fit::geometry {
namespace {

using detail::Cross;
using detail::EdgeKey;
using detail::kCollinearSin;

/// Whether x lies in the closed triangle a, b, c (either orientation).
bool InClosedTriangle(const Point2& a, const Point2& b, const Point2& c, const Point2& x) {
  const double d0 = Cross(a, b, x), d1 = Cross(b, c, x), d2 = Cross(c, a, x);
  const bool negative = d0 < 0 || d1 < 0 || d2 < 0, positive = d0 > 0 || d1 > 0 || d2 > 0;
  return !(negative && positive);
}

/// The boundary still to be cut, as one circular doubly linked list of slots. A slot is a point
/// and the polygon vertex it stands for; a bridge visits its two ends twice, so two slots can
/// stand for one vertex.
class EarClipping {
 public:
  std::vector<Triangle> Run(const Polygon& polygon) {
    int first = 0;
    int outer = AddRing(polygon.outer, first, /*counter_clockwise=*/true);
    first += static_cast<int>(polygon.outer.size());
    if (outer < 0) return {};
    std::vector<std::pair<double, int>> holes;  // (the hole's largest x, one of its slots)
    for (const Ring& ring : polygon.holes) {
      const int hole = AddRing(ring, first, /*counter_clockwise=*/false);
      first += static_cast<int>(ring.size());
      if (hole >= 0) holes.emplace_back(point_[Rightmost(hole)].x(), hole);
    }
    // Rightmost holes first: the ray from a hole's rightmost vertex then meets only the outer
    // boundary and the holes already joined to it.
    std::stable_sort(holes.begin(), holes.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    for (const auto& hole : holes) JoinHole(Rightmost(hole.second), outer);
    CutEars(outer);
    return std::move(triangles_);
  }

 private:
  int AddSlot(const Point2& p, int vertex) {
    point_.push_back(p);
    vertex_.push_back(vertex);
    prev_.push_back(-1);
    next_.push_back(-1);
    return static_cast<int>(point_.size()) - 1;
  }

  /// Links a ring's points into a new loop that runs the wanted way round, drops its flat
  /// vertices, and returns one of its slots (-1 when fewer than three are left).
  int AddRing(const Ring& ring, int first, bool counter_clockwise) {
    const int n = static_cast<int>(ring.size());
    if (n < 3) return -1;
    const bool reverse = (SignedArea(ring) > 0) != counter_clockwise;
    std::vector<int> slots;
    for (int k = 0; k < n; ++k) {
      const int j = reverse ? n - 1 - k : k;
      slots.push_back(AddSlot(ring[j], first + j));
    }
    for (int k = 0; k < n; ++k) {
      next_[slots[k]] = slots[(k + 1) % n];
      prev_[slots[(k + 1) % n]] = slots[k];
    }
    int count = n;
    return DropFlat(slots[0], count);
  }

  void Unlink(int s) {
    next_[prev_[s]] = next_[s];
    prev_[next_[s]] = prev_[s];
  }

  /// Twice the signed area of the corner at s and the bound below which it counts as flat.
  double Turn(int s, double* flat_bound) const {
    const Point2 &a = point_[prev_[s]], &b = point_[s], &c = point_[next_[s]];
    *flat_bound = kCollinearSin * (b - a).norm() * (c - b).norm();
    return Cross(a, b, c);
  }
  /// A straight angle, a spike or a repeated point: the slot's corner covers no area.
  bool Flat(int s) const {
    double bound;
    return std::fabs(Turn(s, &bound)) <= bound;
  }
  /// A left turn (the loop runs counter-clockwise round the area still to cover).
  bool Convex(int s) const {
    double bound;
    return Turn(s, &bound) > bound;
  }

  /// Removes flat slots from the loop through `start` (`count` slots) until none is left.
  /// Returns a slot still in it, or -1 when fewer than three remain.
  int DropFlat(int start, int& count) {
    int s = start;
    for (int checked = 0; count >= 3 && checked < count;) {
      if (Flat(s)) {
        const int before = prev_[s];
        Unlink(s);
        --count;
        s = before;  // its corner changed
        checked = 0;
      } else {
        s = next_[s];
        ++checked;
      }
    }
    return count >= 3 ? s : -1;
  }

  int Rightmost(int start) const {
    int best = start;
    for (int s = next_[start]; s != start; s = next_[s]) {
      const Point2 &p = point_[s], &q = point_[best];
      if (p.x() > q.x() || (p.x() == q.x() && p.y() < q.y())) best = s;
    }
    return best;
  }

  /// Joins the hole whose rightmost slot is m to the loop through `outer` (Eberly, Sec. 5): the
  /// ray from m towards +x meets the loop first at a vertex, which m sees, or inside an edge,
  /// whose endpoint of larger x m sees unless reflex vertices lie in the triangle between m, the
  /// meeting point and that endpoint; then the one of them seen at the least angle to the ray.
  void JoinHole(int m, int outer) {
    const Point2 mp = point_[m];
    double meet_x = std::numeric_limits<double>::infinity();
    int seen = -1, edge_end = -1;  // a vertex met by the ray, or the far endpoint of the edge met
    int s = outer;
    do {
      const int t = next_[s];
      const Point2 &u = point_[s], &v = point_[t];
      double x = meet_x;
      int vertex = -1, end = -1;
      if (u.y() == mp.y() && v.y() == mp.y()) {  // along the ray: its nearer end is met
        vertex = u.x() <= v.x() ? s : t;
        x = point_[vertex].x();
      } else if (u.y() <= mp.y() && mp.y() <= v.y()) {  // upward: the area to cover lies left of it
        if (u.y() == mp.y()) {
          vertex = s;
          x = u.x();
        } else if (v.y() == mp.y()) {
          vertex = t;
          x = v.x();
        } else {
          x = u.x() + (mp.y() - u.y()) * (v.x() - u.x()) / (v.y() - u.y());
          end = u.x() >= v.x() ? s : t;
        }
      }
      if (x >= mp.x() && x < meet_x) {
        meet_x = x;
        seen = vertex;
        edge_end = end;
      }
      s = t;
    } while (s != outer);
    if (seen < 0 && edge_end < 0) return;  // nothing to the right: a hole outside the polygon
    if (seen < 0) {
      seen = edge_end;
      const Point2 meet(meet_x, mp.y()), pp = point_[edge_end];
      double best_tan = std::numeric_limits<double>::infinity(), best_dx = best_tan;
      s = outer;
      do {
        const Point2& x = point_[s];
        if (x != pp && x.x() > mp.x() && !Convex(s) && InClosedTriangle(mp, meet, pp, x)) {
          const double dx = x.x() - mp.x(), tan = std::fabs(x.y() - mp.y()) / dx;
          if (tan < best_tan || (tan == best_tan && dx < best_dx)) {
            best_tan = tan;
            best_dx = dx;
            seen = s;
          }
        }
        s = next_[s];
      } while (s != outer);
    }
    seen = SlotFacing(seen, mp, outer);
    // seen -> m -> the hole round to m again -> seen again -> on as before.
    const int m_again = AddSlot(mp, vertex_[m]), seen_again = AddSlot(point_[seen], vertex_[seen]);
    const int after_seen = next_[seen], before_m = prev_[m];
    next_[seen] = m;
    prev_[m] = seen;
    next_[before_m] = m_again;
    prev_[m_again] = before_m;
    next_[m_again] = seen_again;
    prev_[seen_again] = m_again;
    next_[seen_again] = after_seen;
    prev_[after_seen] = seen_again;
  }

  /// Of the slots at the point of `seen` (an earlier bridge may have put two there), the one
  /// whose corner opens towards `target`.
  int SlotFacing(int seen, const Point2& target, int outer) const {
    int s = outer;
    do {
      if (point_[s] == point_[seen]) {
        const Point2 &a = point_[prev_[s]], &b = point_[s], &c = point_[next_[s]];
        const bool left_of_in = Cross(a, b, target) > 0, left_of_out = Cross(b, c, target) > 0;
        if (Cross(a, b, c) >= 0 ? (left_of_in && left_of_out) : (left_of_in || left_of_out)) return s;
      }
      s = next_[s];
    } while (s != outer);
    return seen;
  }

  /// A convex slot whose triangle with its neighbours holds no other reflex or flat slot of the
  /// loop (a convex one inside would bring a reflex one with it). Slots at the triangle's corners
  /// are the bridges' second visits and do not count.
  bool IsEar(int s) const {
    if (!Convex(s)) return false;
    const int a = prev_[s], c = next_[s];
    const Point2 &pa = point_[a], &pb = point_[s], &pc = point_[c];
    const double x0 = std::min({pa.x(), pb.x(), pc.x()}), x1 = std::max({pa.x(), pb.x(), pc.x()});
    const double y0 = std::min({pa.y(), pb.y(), pc.y()}), y1 = std::max({pa.y(), pb.y(), pc.y()});
    for (int t = next_[c]; t != a; t = next_[t]) {
      const Point2& x = point_[t];
      if (x.x() < x0 || x.x() > x1 || x.y() < y0 || x.y() > y1) continue;
      if (x == pa || x == pb || x == pc || Convex(t)) continue;
      if (InClosedTriangle(pa, pb, pc, x)) return false;
    }
    return true;
  }

  void Cut(int s) {
    triangles_.push_back({vertex_[prev_[s]], vertex_[s], vertex_[next_[s]]});
    Unlink(s);
  }

  /// How well shaped the ear at s would be: 4 sqrt(3) area / the sum of its squared sides (1 for
  /// an equilateral triangle, 0 for a flat one). Cutting the best ear first keeps slivers out, so
  /// that the convex merging afterwards has fewer, fuller triangles to join.
  double EarQuality(int s) const {
    const Point2 &a = point_[prev_[s]], &b = point_[s], &c = point_[next_[s]];
    const double sides = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
    return sides > 0 ? 2 * std::sqrt(3.0) * Cross(a, b, c) / sides : 0;
  }

  void Refresh(int s) {
    ear_[s] = IsEar(s);
    quality_[s] = ear_[s] ? EarQuality(s) : 0;
  }

  /// After a slot turned convex or left the loop, slots it kept from being ears may be ears now:
  /// the convex ones whose triangle holds its point.
  void RefreshAround(const Point2& x, int start, int count) {
    for (int k = 0, t = start; k < count; ++k, t = next_[t]) {
      if (ear_[t] || !Convex(t)) continue;
      if (InClosedTriangle(point_[prev_[t]], point_[t], point_[next_[t]], x)) Refresh(t);
    }
  }

  /// Takes slot s out of the loop (cutting its ear when `cut`) and brings its neighbours' and
  /// their dependants' ear state up to date.
  void Remove(int s, bool cut, int& count) {
    const int a = prev_[s], c = next_[s];
    const bool a_convex = Convex(a), c_convex = Convex(c);
    const Point2 at = point_[s];
    if (cut) Cut(s);
    else Unlink(s);
    --count;
    Refresh(a);
    Refresh(c);
    if (!cut) RefreshAround(at, a, count);  // a flat slot kept others from being ears
    if (!a_convex && Convex(a)) RefreshAround(point_[a], a, count);
    if (!c_convex && Convex(c)) RefreshAround(point_[c], c, count);
  }

  /// Cuts ears, the best shaped first, until a triangle is left.
  void CutEars(int start) {
    int count = 1;
    for (int s = next_[start]; s != start; s = next_[s]) ++count;
    start = DropFlat(start, count);
    if (start < 0) return;
    ear_.assign(point_.size(), false);
    quality_.assign(point_.size(), 0);
    for (int k = 0, s = start; k < count; ++k, s = next_[s]) Refresh(s);
    while (count > 3) {
      int best = -1, flat = -1;
      for (int k = 0, s = start; k < count && flat < 0; ++k, s = next_[s]) {
        if (Flat(s)) flat = s;
        else if (ear_[s] && (best < 0 || quality_[s] > quality_[best])) best = s;
      }
      if (flat >= 0) {
        start = prev_[flat];
        Remove(flat, /*cut=*/false, count);
        continue;
      }
      if (best < 0) {
        // No ear: the loop crosses itself (corrupt input). Cut its most convex corner, or drop a
        // slot when none is convex, so that the cutting ends.
        double best_turn = 0;
        for (int k = 0, s = start; k < count; ++k, s = next_[s]) {
          double bound;
          const double turn = Turn(s, &bound);
          if (turn > bound && turn > best_turn) {
            best_turn = turn;
            best = s;
          }
        }
        const int victim = best >= 0 ? best : start;
        start = prev_[victim];
        Remove(victim, /*cut=*/best >= 0, count);
        continue;
      }
      start = prev_[best];
      Remove(best, /*cut=*/true, count);
    }
    if (count == 3 && Convex(start)) Cut(start);
  }

  std::vector<Point2> point_;
  std::vector<int> vertex_, prev_, next_;
  std::vector<bool> ear_;        // per slot: an ear now (CutEars)
  std::vector<double> quality_;  // ... and its EarQuality
  std::vector<Triangle> triangles_;
};

/// Whether d lies strictly inside the circle through a, b, c (counter-clockwise), by more than
/// rounding: the classic determinant of the lifted points, relative to its terms' size.
bool InCircumcircle(const Point2& a, const Point2& b, const Point2& c, const Point2& d) {
  const Point2 u = a - d, v = b - d, w = c - d;
  const double lu = u.squaredNorm(), lv = v.squaredNorm(), lw = w.squaredNorm();
  const double det = lu * (v.x() * w.y() - v.y() * w.x()) - lv * (u.x() * w.y() - u.y() * w.x()) + lw * (u.x() * v.y() - u.y() * v.x());
  const double scale = (lu + lv + lw) * (u.norm() * v.norm() + v.norm() * w.norm() + w.norm() * u.norm());
  return det > 1e-12 * scale;
}

/// Lawson's flips: while two triangles across a shared edge have a vertex inside the other's
/// circumcircle, the edge is replaced by the other diagonal of their quadrilateral. Boundary
/// edges (those of one triangle only) stay, so this ends at the constrained Delaunay
/// triangulation, the one whose smallest angle is largest: no long slivers from a far corner,
/// which the convex merging cannot absorb and which make poor contact geometry in the simulator.
void FlipToDelaunay(const std::vector<Point2>& v, std::vector<Triangle>& triangles) {
  std::unordered_map<uint64_t, int> owner;  // directed edge -> triangle; -1 when two share it
  auto own = [&](int t) {
    for (int k = 0; k < 3; ++k) {
      const auto [it, fresh] = owner.emplace(EdgeKey(triangles[t][k], triangles[t][(k + 1) % 3]), t);
      if (!fresh) it->second = -1;  // a polygon touching itself: leave that edge alone
    }
  };
  auto disown = [&](int t) {
    for (int k = 0; k < 3; ++k) {
      const auto it = owner.find(EdgeKey(triangles[t][k], triangles[t][(k + 1) % 3]));
      if (it != owner.end() && it->second == t) owner.erase(it);
    }
  };
  for (int t = 0; t < static_cast<int>(triangles.size()); ++t) own(t);
  std::vector<std::pair<int, int>> stack;  // edges to check
  for (const Triangle& t : triangles)
    for (int k = 0; k < 3; ++k) stack.emplace_back(t[k], t[(k + 1) % 3]);
  // Each flip raises the smallest angle of the pair, so this ends; the bound guards rounding.
  for (size_t budget = 50 * triangles.size() + 100; !stack.empty() && budget > 0; --budget) {
    const int a = stack.back().first, b = stack.back().second;
    stack.pop_back();
    const auto i = owner.find(EdgeKey(a, b)), j = owner.find(EdgeKey(b, a));
    if (i == owner.end() || j == owner.end() || i->second < 0 || j->second < 0 || i->second == j->second) continue;
    const int t1 = i->second, t2 = j->second;
    auto third = [&](int t) {
      for (int k : triangles[t])
        if (k != a && k != b) return k;
      return -1;
    };
    const int c = third(t1), d = third(t2);  // t1 = (a, b, c), t2 = (b, a, d), both counter-clockwise
    if (c < 0 || d < 0 || c == d || !InCircumcircle(v[a], v[b], v[c], v[d])) continue;
    // The quadrilateral a, d, b, c must be strictly convex at a and b for the other diagonal.
    if (!(Cross(v[d], v[a], v[c]) < 0 && Cross(v[c], v[b], v[d]) < 0)) continue;
    if (!(Cross(v[a], v[d], v[c]) > 0 && Cross(v[d], v[b], v[c]) > 0)) continue;
    disown(t1);
    disown(t2);
    triangles[t1] = {a, d, c};
    triangles[t2] = {d, b, c};
    own(t1);
    own(t2);
    for (const auto& e : {std::pair{a, d}, std::pair{d, b}, std::pair{b, c}, std::pair{c, a}}) stack.push_back(e);
  }
}

}  // namespace

std::vector<Point2> TriangulationVertices(const Polygon& polygon) {
  std::vector<Point2> v(polygon.outer);
  for (const Ring& h : polygon.holes) v.insert(v.end(), h.begin(), h.end());
  return v;
}

std::vector<Triangle> Triangulate(const Polygon& polygon) {
  std::vector<Triangle> triangles = EarClipping().Run(polygon);
  FlipToDelaunay(TriangulationVertices(polygon), triangles);
  return triangles;
}

}  // namespace form2fit::geometry
