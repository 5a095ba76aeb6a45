#include "form2fit/geometry/convex_decomposition.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <utility>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/polygon_detail.h"

namespace form2fit::geometry {
namespace {

using detail::Cross;
using detail::IsZeroArea;
using detail::kCollinearSin;

// ---- Ear clipping ------------------------------------------------------------------------
// A port of the linked-list ear clipper of mapbox/earcut (ISC licence), after D. Eberly,
// "Triangulation by Ear Clipping" (2002): holes are bridged to the outer ring through mutually
// visible vertices (Sec. 5), then ears are cut; collinear and duplicate vertices are filtered, and
// polygons where no ear is found are split along a valid diagonal. Orientation helper `Area` below
// is earcut's: negative for a left (counter-clockwise) turn.

class EarClipper {
 public:
  /// Triangles as vertex indices into the concatenation of outer and hole rings, CCW.
  std::vector<std::array<int, 3>> Triangulate(const Polygon& polygon) {
    nodes_.clear();
    triangles_.clear();
    int base = 0;
    int outer = LinkedList(polygon.outer, base);
    base += static_cast<int>(polygon.outer.size());
    if (outer < 0 || N(outer).next == N(outer).prev) return triangles_;
    std::vector<int> queue;
    for (const Ring& hole : polygon.holes) {
      const int list = LinkedList(hole, base);
      base += static_cast<int>(hole.size());
      if (list < 0) continue;
      if (list == N(list).next) N(list).steiner = true;
      queue.push_back(Leftmost(list));
    }
    std::sort(queue.begin(), queue.end(), [this](int a, int b) {
      return N(a).x < N(b).x || (N(a).x == N(b).x && N(a).y < N(b).y);
    });
    for (int hole : queue) outer = EliminateHole(hole, outer);
    EarcutLinked(FilterPoints(outer, -1), 0);
    return triangles_;
  }

 private:
  struct Node {
    int i;        // vertex index
    double x, y;  // coordinates
    int prev = -1, next = -1;
    bool steiner = false;
  };

  Node& N(int k) { return nodes_[k]; }

  int InsertNode(int i, const Point2& p, int last) {
    const int k = static_cast<int>(nodes_.size());
    nodes_.push_back(Node{i, p.x(), p.y()});
    if (last < 0) {
      N(k).prev = k;
      N(k).next = k;
    } else {
      N(k).next = N(last).next;
      N(k).prev = last;
      N(N(last).next).prev = k;
      N(last).next = k;
    }
    return k;
  }

  // The ring is already oriented (outer CCW, holes CW) by the caller.
  int LinkedList(const Ring& ring, int base) {
    int last = -1;
    for (size_t j = 0; j < ring.size(); ++j) last = InsertNode(base + static_cast<int>(j), ring[j], last);
    if (last >= 0 && Equals(last, N(last).next)) {
      RemoveNode(last);
      last = N(last).next;
    }
    return last;
  }

  void RemoveNode(int p) {
    N(N(p).next).prev = N(p).prev;
    N(N(p).prev).next = N(p).next;
  }

  bool Equals(int a, int b) { return N(a).x == N(b).x && N(a).y == N(b).y; }

  double Area(int p, int q, int r) {
    const Node &P = N(p), &Q = N(q), &R = N(r);
    return (Q.y - P.y) * (R.x - Q.x) - (Q.x - P.x) * (R.y - Q.y);
  }

  // Collinear within kCollinearSin (relative), so that floating-point "almost collinear" vertices
  // do not leave slivers or tiny reflex angles behind.
  bool Collinear(int p, int q, int r) {
    const Node &P = N(p), &Q = N(q), &R = N(r);
    const double l0 = std::hypot(Q.x - P.x, Q.y - P.y), l1 = std::hypot(R.x - Q.x, R.y - Q.y);
    return std::fabs(Area(p, q, r)) <= kCollinearSin * l0 * l1;
  }

  int FilterPoints(int start, int end) {
    if (start < 0) return start;
    if (end < 0) end = start;
    int p = start;
    bool again;
    do {
      again = false;
      if (!N(p).steiner && (Equals(p, N(p).next) || Collinear(N(p).prev, p, N(p).next))) {
        RemoveNode(p);
        p = end = N(p).prev;
        if (p == N(p).next) break;
        again = true;
      } else {
        p = N(p).next;
      }
    } while (again || p != end);
    return end;
  }

  void EarcutLinked(int ear, int pass) {
    if (ear < 0) return;
    int stop = ear;
    while (N(ear).prev != N(ear).next) {
      const int prev = N(ear).prev, next = N(ear).next;
      if (IsEar(ear)) {
        triangles_.push_back({N(prev).i, N(ear).i, N(next).i});
        RemoveNode(ear);
        // Skipping the next vertex leads to fewer sliver triangles.
        ear = N(next).next;
        stop = N(next).next;
        continue;
      }
      ear = next;
      if (ear == stop) {
        if (pass == 0) {
          EarcutLinked(FilterPoints(ear, -1), 1);
        } else if (pass == 1) {
          EarcutLinked(CureLocalIntersections(FilterPoints(ear, -1)), 2);
        } else {
          SplitEarcut(ear);
        }
        break;
      }
    }
  }

  bool IsEar(int ear) {
    const int a = N(ear).prev, b = ear, c = N(ear).next;
    if (Area(a, b, c) >= 0) return false;  // reflex or flat: not an ear
    const Node &A = N(a), &B = N(b), &C = N(c);
    const double x0 = std::min({A.x, B.x, C.x}), x1 = std::max({A.x, B.x, C.x});
    const double y0 = std::min({A.y, B.y, C.y}), y1 = std::max({A.y, B.y, C.y});
    for (int p = N(c).next; p != a; p = N(p).next) {
      const Node& P = N(p);
      if (P.x >= x0 && P.x <= x1 && P.y >= y0 && P.y <= y1 && !(P.x == A.x && P.y == A.y) &&
          PointInTriangle(A.x, A.y, B.x, B.y, C.x, C.y, P.x, P.y) && Area(P.prev, p, P.next) >= 0) {
        return false;
      }
    }
    return true;
  }

  int CureLocalIntersections(int start) {
    int p = start;
    do {
      const int a = N(p).prev, b = N(N(p).next).next;
      if (!Equals(a, b) && Intersects(a, p, N(p).next, b) && LocallyInside(a, b) && LocallyInside(b, a)) {
        triangles_.push_back({N(a).i, N(p).i, N(b).i});
        RemoveNode(p);
        RemoveNode(N(p).next);
        p = start = b;
      }
      p = N(p).next;
    } while (p != start);
    return FilterPoints(p, -1);
  }

  void SplitEarcut(int start) {
    int a = start;
    do {
      for (int b = N(N(a).next).next; b != N(a).prev; b = N(b).next) {
        if (N(a).i != N(b).i && IsValidDiagonal(a, b)) {
          int c = SplitPolygon(a, b);
          a = FilterPoints(a, N(a).next);
          c = FilterPoints(c, N(c).next);
          EarcutLinked(a, 0);
          EarcutLinked(c, 0);
          return;
        }
      }
      a = N(a).next;
    } while (a != start);
  }

  int Leftmost(int start) {
    int p = start, left = start;
    do {
      if (N(p).x < N(left).x || (N(p).x == N(left).x && N(p).y < N(left).y)) left = p;
      p = N(p).next;
    } while (p != start);
    return left;
  }

  int EliminateHole(int hole, int outer) {
    const int bridge = FindHoleBridge(hole, outer);
    if (bridge < 0) return outer;
    const int bridge_reverse = SplitPolygon(bridge, hole);
    FilterPoints(bridge_reverse, N(bridge_reverse).next);
    return FilterPoints(bridge, N(bridge).next);
  }

  // Eberly Sec. 5: cast a ray from the hole's leftmost vertex towards -x, take the nearest edge it
  // hits and that edge's leftmost endpoint; if reflex vertices lie in the triangle between the
  // hole vertex, the hit point and that endpoint, take the one at the smallest angle to the ray.
  int FindHoleBridge(int hole, int outer) {
    int p = outer;
    const double hx = N(hole).x, hy = N(hole).y;
    double qx = -std::numeric_limits<double>::infinity();
    int m = -1;
    if (Equals(hole, p)) return p;
    do {
      const int pn = N(p).next;
      if (Equals(hole, pn)) return pn;
      if (hy <= N(p).y && hy >= N(pn).y && N(pn).y != N(p).y) {
        const double x = N(p).x + (hy - N(p).y) * (N(pn).x - N(p).x) / (N(pn).y - N(p).y);
        if (x <= hx && x > qx) {
          qx = x;
          m = N(p).x < N(pn).x ? p : pn;
          if (x == hx) return m;  // hole touches an outer edge: take its leftmost endpoint
        }
      }
      p = pn;
    } while (p != outer);
    if (m < 0) return -1;

    const int stop = m;
    const double mx = N(m).x, my = N(m).y;
    double tan_min = std::numeric_limits<double>::infinity();
    p = m;
    do {
      const Node& P = N(p);
      if (hx >= P.x && P.x >= mx && hx != P.x &&
          PointInTriangle(hy < my ? hx : qx, hy, mx, my, hy < my ? qx : hx, hy, P.x, P.y)) {
        const double tan = std::fabs(hy - P.y) / (hx - P.x);
        if (LocallyInside(p, hole) &&
            (tan < tan_min ||
             (tan == tan_min && (P.x > N(m).x || (P.x == N(m).x && SectorContainsSector(m, p)))))) {
          m = p;
          tan_min = tan;
        }
      }
      p = N(p).next;
    } while (p != stop);
    return m;
  }

  bool SectorContainsSector(int m, int p) {
    return Area(N(m).prev, m, N(p).prev) < 0 && Area(N(p).next, m, N(m).next) < 0;
  }

  static bool PointInTriangle(double ax, double ay, double bx, double by, double cx, double cy, double px,
                              double py) {
    return (cx - px) * (ay - py) >= (ax - px) * (cy - py) && (ax - px) * (by - py) >= (bx - px) * (ay - py) &&
           (bx - px) * (cy - py) >= (cx - px) * (by - py);
  }

  bool IsValidDiagonal(int a, int b) {
    const Node &A = N(a), &B = N(b);
    return N(A.next).i != B.i && N(A.prev).i != B.i && !IntersectsPolygon(a, b) &&
           ((LocallyInside(a, b) && LocallyInside(b, a) && MiddleInside(a, b) &&
             (Area(A.prev, a, B.prev) != 0 || Area(a, B.prev, b) != 0)) ||
            (Equals(a, b) && Area(A.prev, a, A.next) > 0 && Area(B.prev, b, B.next) > 0));
  }

  static int Sign(double v) { return v > 0 ? 1 : (v < 0 ? -1 : 0); }

  bool OnSegment(int p, int q, int r) {
    const Node &P = N(p), &Q = N(q), &R = N(r);
    return Q.x <= std::max(P.x, R.x) && Q.x >= std::min(P.x, R.x) && Q.y <= std::max(P.y, R.y) &&
           Q.y >= std::min(P.y, R.y);
  }

  bool Intersects(int p1, int q1, int p2, int q2) {
    const int o1 = Sign(Area(p1, q1, p2)), o2 = Sign(Area(p1, q1, q2));
    const int o3 = Sign(Area(p2, q2, p1)), o4 = Sign(Area(p2, q2, q1));
    if (o1 != o2 && o3 != o4) return true;
    if (o1 == 0 && OnSegment(p1, p2, q1)) return true;
    if (o2 == 0 && OnSegment(p1, q2, q1)) return true;
    if (o3 == 0 && OnSegment(p2, p1, q2)) return true;
    if (o4 == 0 && OnSegment(p2, q1, q2)) return true;
    return false;
  }

  bool IntersectsPolygon(int a, int b) {
    int p = a;
    do {
      const int pn = N(p).next;
      if (N(p).i != N(a).i && N(pn).i != N(a).i && N(p).i != N(b).i && N(pn).i != N(b).i &&
          Intersects(p, pn, a, b)) {
        return true;
      }
      p = pn;
    } while (p != a);
    return false;
  }

  bool LocallyInside(int a, int b) {
    const int ap = N(a).prev, an = N(a).next;
    return Area(ap, a, an) < 0 ? Area(a, b, an) >= 0 && Area(a, ap, b) >= 0
                               : Area(a, b, ap) < 0 || Area(a, an, b) < 0;
  }

  bool MiddleInside(int a, int b) {
    int p = a;
    bool inside = false;
    const double px = (N(a).x + N(b).x) / 2, py = (N(a).y + N(b).y) / 2;
    do {
      const Node &P = N(p), &Q = N(P.next);
      if (((P.y > py) != (Q.y > py)) && Q.y != P.y && (px < (Q.x - P.x) * (py - P.y) / (Q.y - P.y) + P.x)) {
        inside = !inside;
      }
      p = P.next;
    } while (p != a);
    return inside;
  }

  // Links a to b with a bridge; if a and b are in one ring it splits it in two, if they are in
  // different rings it merges them. Returns the copy of b on the other side of the bridge.
  int SplitPolygon(int a, int b) {
    const int a2 = static_cast<int>(nodes_.size());
    nodes_.push_back(Node{N(a).i, N(a).x, N(a).y});
    const int b2 = static_cast<int>(nodes_.size());
    nodes_.push_back(Node{N(b).i, N(b).x, N(b).y});
    const int an = N(a).next, bp = N(b).prev;
    N(a).next = b;
    N(b).prev = a;
    N(a2).next = an;
    N(an).prev = a2;
    N(b2).next = a2;
    N(a2).prev = b2;
    N(bp).next = b2;
    N(b2).prev = bp;
    return b2;
  }

  std::vector<Node> nodes_;
  std::vector<std::array<int, 3>> triangles_;
};

// True if the turn p -> q -> r is left or straight, within kCollinearSin.
bool ConvexTurn(const Point2& p, const Point2& q, const Point2& r) {
  return Cross(p, q, r) >= -kCollinearSin * (q - p).norm() * (r - q).norm();
}

// Hertel & Mehlhorn, "Fast triangulation of the plane with respect to simple polygons" (1983):
// remove diagonals of a triangulation whenever both pieces they separate merge into a convex one.
std::vector<Ring> HertelMehlhorn(const std::vector<Point2>& points, const std::vector<std::array<int, 3>>& triangles) {
  const int num_tris = static_cast<int>(triangles.size());
  std::vector<std::vector<int>> pieces(num_tris);
  std::vector<int> parent(num_tris);
  for (int t = 0; t < num_tris; ++t) {
    pieces[t] = {triangles[t][0], triangles[t][1], triangles[t][2]};
    parent[t] = t;
  }
  auto find = [&parent](int t) {
    while (parent[t] != t) t = parent[t] = parent[parent[t]];
    return t;
  };
  auto key = [](int a, int b) { return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b); };

  // Directed triangle edges; an edge whose reverse also belongs to a triangle is a diagonal.
  std::unordered_map<uint64_t, int> edge_owner;
  edge_owner.reserve(3 * num_tris);
  for (int t = 0; t < num_tris; ++t) {
    for (int k = 0; k < 3; ++k) edge_owner.emplace(key(triangles[t][k], triangles[t][(k + 1) % 3]), t);
  }
  struct Diagonal {
    int a, b, left, right;  // left owns a -> b, right owns b -> a
  };
  std::vector<Diagonal> diagonals;
  for (int t = 0; t < num_tris; ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = triangles[t][k], b = triangles[t][(k + 1) % 3];
      if (a >= b) continue;
      auto it = edge_owner.find(key(b, a));
      if (it != edge_owner.end() && it->second != t) diagonals.push_back({a, b, t, it->second});
    }
  }

  // Rotates ring so that it starts at the vertex following the edge from -> to; returns false if
  // the ring has no such edge.
  auto rotate_after = [](std::vector<int>& ring, int from, int to) {
    const size_t n = ring.size();
    for (size_t k = 0; k < n; ++k) {
      if (ring[k] == from && ring[(k + 1) % n] == to) {
        std::rotate(ring.begin(), ring.begin() + (k + 1) % n, ring.end());
        return true;
      }
    }
    return false;
  };

  for (const Diagonal& d : diagonals) {
    const int p = find(d.left), q = find(d.right);
    if (p == q) continue;  // already merged around a hole bridge: merging again would enclose it
    std::vector<int>& P = pieces[p];
    std::vector<int>& Q = pieces[q];
    // P = [b, ..., a] and Q = [a, ..., b] after rotation. A degenerate outline (repeated or
    // collinear vertices, as a corrupt mesh's footprint has: fuzz/regressions/mesh) can leave a
    // diagonal that is not an edge of both pieces: they stay apart, convex as they are.
    if (!rotate_after(P, d.a, d.b) || !rotate_after(Q, d.b, d.a)) continue;
    const size_t np = P.size(), nq = Q.size();
    const Point2& a = points[d.a];
    const Point2& b = points[d.b];
    if (!ConvexTurn(points[P[np - 2]], a, points[Q[1]]) || !ConvexTurn(points[Q[nq - 2]], b, points[P[1]])) {
      continue;
    }
    P.insert(P.end(), Q.begin() + 1, Q.end() - 1);
    Q.clear();
    parent[q] = p;
  }

  std::vector<Ring> out;
  for (int t = 0; t < num_tris; ++t) {
    if (find(t) != t) continue;
    Ring ring;
    for (int v : pieces[t]) ring.push_back(points[v]);
    // Drop vertices where merging left a straight angle.
    Ring clean;
    const size_t n = ring.size();
    for (size_t k = 0; k < n; ++k) {
      const Point2& prev = ring[(k + n - 1) % n];
      const Point2& next = ring[(k + 1) % n];
      const double cross = Cross(prev, ring[k], next);
      if (std::fabs(cross) > kCollinearSin * (ring[k] - prev).norm() * (next - ring[k]).norm()) {
        clean.push_back(ring[k]);
      }
    }
    if (clean.size() >= 3) out.push_back(std::move(clean));
  }
  return out;
}

}  // namespace

// ---- Convex decomposition ------------------------------------------------------------------

std::vector<Ring> ConvexDecomposition(const Polygon& polygon) {
  const Polygon p = Normalized(polygon);
  ProblemList problems("ConvexDecomposition");
  auto check = [&problems](const Ring& ring, const std::string& name) {
    if (ring.size() < 3) {
      problems.Add(name, fmt::format("ring has {} distinct vertices, need >= 3", ring.size()));
    } else if (IsZeroArea(ring)) {
      problems.Add(name, fmt::format("ring has zero area ({} m^2)", std::fabs(SignedArea(ring))));
    }
  };
  check(p.outer, "outer");
  for (size_t h = 0; h < p.holes.size(); ++h) check(p.holes[h], fmt::format("holes[{}]", h));
  problems.ThrowIfAny();

  std::vector<Point2> points(p.outer);
  for (const Ring& hole : p.holes) points.insert(points.end(), hole.begin(), hole.end());
  EarClipper clipper;
  std::vector<std::array<int, 3>> triangles = clipper.Triangulate(p);
  // Flat triangles (from collinear vertices) cover nothing; drop them.
  triangles.erase(std::remove_if(triangles.begin(), triangles.end(),
                                 [&points](const std::array<int, 3>& t) {
                                   return !(Cross(points[t[0]], points[t[1]], points[t[2]]) > 0);
                                 }),
                  triangles.end());
  return HertelMehlhorn(points, triangles);
}

std::vector<Ring> ConvexDecomposition(const PolygonSet& polygons) {
  std::vector<Ring> out;
  for (const Polygon& polygon : polygons) {
    std::vector<Ring> pieces = ConvexDecomposition(polygon);
    out.insert(out.end(), std::make_move_iterator(pieces.begin()), std::make_move_iterator(pieces.end()));
  }
  return out;
}

Ring ConvexHull(std::vector<Point2> points) {
  std::sort(points.begin(), points.end(), [](const Point2& a, const Point2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  auto cross = [](const Point2& o, const Point2& a, const Point2& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  Ring hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

std::vector<Ring> ApproximateConvexDecomposition(const PolygonSet& polygons, double tolerance) {
  std::vector<Ring> pieces = ConvexDecomposition(polygons);
  std::vector<double> areas;
  for (const Ring& r : pieces) areas.push_back(std::fabs(SignedArea(r)));
  // Two pieces are neighbours when they share at least two vertices (a diagonal of the partition).
  auto shares_edge = [](const Ring& a, const Ring& b) {
    constexpr double kSame = 1e-12;  // m^2: vertices of one partition coincide exactly
    int shared = 0;
    for (const auto& p : a)
      for (const auto& q : b)
        if ((p - q).squaredNorm() < kSame && ++shared >= 2) return true;
    return false;
  };
  // A merged hull must also stay within `tolerance` of the outline: the area bound alone let one
  // hull bridge a concavity 2.3 mm deep (the turtle's flippers), deeper than a cavity's clearance.
  const PolygonSet allowed = Offset(polygons, tolerance);
  constexpr double kOutsideEps = 1e-8;  // m^2 (0.01 mm^2): Clipper's rounding of the offset arcs
  while (pieces.size() > 1) {
    double best_excess = std::numeric_limits<double>::infinity();
    size_t bi = 0, bj = 0;
    Ring best_hull;
    for (size_t i = 0; i < pieces.size(); ++i)
      for (size_t j = i + 1; j < pieces.size(); ++j) {
        if (!shares_edge(pieces[i], pieces[j])) continue;
        std::vector<Point2> pts = pieces[i];
        pts.insert(pts.end(), pieces[j].begin(), pieces[j].end());
        Ring hull = ConvexHull(pts);
        const double area = std::fabs(SignedArea(hull));
        const double excess = area - areas[i] - areas[j];
        if (excess > tolerance * std::sqrt(area) || excess >= best_excess) continue;
        if (Area(Difference({Polygon{hull, {}}}, allowed)) > kOutsideEps) continue;
        best_excess = excess;
        bi = i;
        bj = j;
        best_hull = std::move(hull);
      }
    if (best_hull.empty()) break;
    pieces[bi] = std::move(best_hull);
    areas[bi] = std::fabs(SignedArea(pieces[bi]));
    pieces.erase(pieces.begin() + long(bj));
    areas.erase(areas.begin() + long(bj));
  }
  return pieces;
}

}  // namespace form2fit::geometry
