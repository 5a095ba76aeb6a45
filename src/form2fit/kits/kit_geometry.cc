#include "form2fit/kits/kit_geometry.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/geometry/convex_decomposition.h"

namespace form2fit::kits {
namespace {

namespace g = geometry;
/// Hole outlines are simplified at 0.3 mm before building walls: fewer wedges, sub-pixel change.
constexpr double kWallSimplifyTolerance = 0.0003;
/// How far (metres) a merged wall piece may bulge past the true drafted wall.
constexpr double kWallSliver = 0.0003;
/// Plate prisms may bridge concavities this deep (metres) of the drafted openings' outline.
constexpr double kPlateSliver = 0.0003;
/// Pieces thinner than this volume (m^3, 0.5 mm^3) are dropped: qhull cannot hull flat sets.
constexpr double kMinPieceVolume = 5e-10;
/// Area (m^2, 0.1 mm^2) by which the drafted openings may exceed their union: Clipper rounds
/// to 1e-7 m, which over a metre of outline is 1e-7 m^2.
constexpr double kOverlapArea = 1e-7;

ConvexPiece Prism(const g::Ring& ring, double z0, double z1) {
  ConvexPiece p;
  for (const auto& v : ring) {
    p.emplace_back(v.x(), v.y(), z0);
    p.emplace_back(v.x(), v.y(), z1);
  }
  return p;
}

std::string KitContext(const KitModel& kit) { return kit.path.empty() ? kit.name : kit.path.string(); }

/// Mitred corners move delta / sin(angle / 2): past this factor a corner is bevelled first.
constexpr double kMiterLimit = 2.0;
/// Length of the bevel cut at a sharp corner, metres.
constexpr double kBevel = 0.0003;

/// Cuts corners whose mitred offset by delta would spike further than kMiterLimit * |delta|.
g::Ring BevelSharpCorners(const g::Ring& ring, double delta) {
  const g::Ring moved = g::MiterOffsetRing(ring, delta);
  g::Ring out;
  const size_t n = ring.size();
  for (size_t i = 0; i < n; ++i) {
    if ((moved[i] - ring[i]).norm() <= kMiterLimit * std::fabs(delta)) {
      out.push_back(ring[i]);
      continue;
    }
    const g::Point2& prev = ring[(i + n - 1) % n];
    const g::Point2& next = ring[(i + 1) % n];
    const double c1 = std::min(kBevel, 0.3 * (ring[i] - prev).norm()), c2 = std::min(kBevel, 0.3 * (next - ring[i]).norm());
    out.push_back(ring[i] + (prev - ring[i]).normalized() * c1);
    out.push_back(ring[i] + (next - ring[i]).normalized() * c2);
  }
  return out;
}

/// True if `top` is a valid drafted version of `bottom`: simple, same orientation, no spikes.
bool ValidDraft(const g::Ring& bottom, const g::Ring& top, double delta) {
  if (!g::IsSimple(top) || g::SignedArea(top) * g::SignedArea(bottom) <= 0) return false;
  for (size_t i = 0; i < top.size(); ++i)
    if ((top[i] - bottom[i]).norm() > 1.5 * kMiterLimit * std::fabs(delta) + 1e-9) return false;
  return true;
}

/// The mitred top ring of a wall: the full draft where the shape allows it, otherwise the largest
/// of draft/2, draft/4, ... that keeps the ring simple (narrow tongues of plate between two
/// features cannot lean back by the full draft), and vertical walls as the last resort.
/// Plan-view area of the wall strip between bottom ring b and top ring t over edges first..last.
double WedgeArea(const g::Ring& b, const g::Ring& t, size_t first, size_t last) {
  const size_t n = b.size();
  double area = 0;
  for (size_t i = first;; i = (i + 1) % n) {
    const size_t j = (i + 1) % n;
    area += std::fabs(g::SignedArea(g::Ring{b[i], b[j], t[j], t[i]}));
    if (i == last) break;
  }
  return area;
}

/// Groups consecutive wall edges into runs whose strips are convex up to kWallSliver: a run's
/// convex hull may reach kWallSliver metres past the true wall (into the drafted opening, far
/// less than the clearance), so curved walls need a few pieces instead of one per edge.
std::vector<std::pair<size_t, size_t>> WallRuns(const g::Ring& b, const g::Ring& t) {
  const size_t n = b.size();
  std::vector<std::pair<size_t, size_t>> runs;
  size_t first = 0;
  while (first < n) {
    size_t last = first;
    while (last + 1 < n) {
      std::vector<g::Point2> pts;
      for (size_t k = first; k <= last + 2 && k <= n; ++k) {
        pts.push_back(b[k % n]);
        pts.push_back(t[k % n]);
      }
      const double hull = std::fabs(g::SignedArea(g::ConvexHull(pts)));
      const double chord = (b[(last + 2) % n] - b[first]).norm() + 1e-9;
      if (hull - WedgeArea(b, t, first, last + 1) > kWallSliver * chord) break;
      ++last;
    }
    runs.emplace_back(first, last);
    first = last + 1;
  }
  return runs;
}

/// `b` should already have its sharp corners bevelled (BevelSharpCorners).
g::Ring DraftRing(const g::Ring& b, double delta) {
  for (double d = delta; std::fabs(d) > 1e-4; d /= 2) {
    g::Ring t = g::MiterOffsetRing(b, d);
    if (ValidDraft(b, t, d)) return t;
  }
  return b;
}

}  // namespace

std::vector<ConvexPiece> BuildPlatePieces(const KitModel& kit) {
  std::vector<ConvexPiece> pieces;
  const g::Polygon plate = kit.PlateOutline();
  std::set<double, std::greater<double>> depths;
  for (const auto& s : kit.slots) depths.insert(s.depth);
  const std::vector<double> d(depths.begin(), depths.end());

  pieces.push_back(Prism(plate.outer, 0.0, kit.thickness - d.front()));
  g::PolygonSet previous_top;
  for (size_t k = 0; k < d.size(); ++k) {
    const double z0 = kit.thickness - d[k];
    const double z1 = k + 1 < d.size() ? kit.thickness - d[k + 1] : kit.thickness;
    g::PolygonSet floor;
    for (size_t i = 0; i < kit.slots.size(); ++i)
      if (kit.slots[i].depth >= d[k] - 1e-9) floor = g::Union(floor, kit.CavityFloorOutline(int(i)));
    g::PolygonSet bottom = g::Union(floor, previous_top);
    for (auto& p : bottom) p = g::Simplify(p, kWallSimplifyTolerance);

    // Top opening: outer rings grow, islands (holes of the opening) shrink. A wall leans back by
    // the kit's draft over the full depth of the deepest cavity it belongs to, so this band takes
    // its share: cavities of several depths all open by `draft` in total.
    g::PolygonSet top;
    for (auto& p : bottom) {
      double deepest = d[k];
      for (size_t i = 0; i < kit.slots.size(); ++i)
        if (kit.slots[i].depth > deepest && g::Area(g::Intersection({p}, kit.CavityFloorOutline(int(i)))) > 0)
          deepest = kit.slots[i].depth;
      const double delta = kit.draft * (z1 - z0) / deepest;
      p.outer = BevelSharpCorners(p.outer, delta);
      for (auto& h : p.holes) h = BevelSharpCorners(h, -delta);
      g::Polygon t;
      t.outer = DraftRing(p.outer, delta);
      for (auto& h : p.holes) t.holes.push_back(DraftRing(h, -delta));
      top.push_back(t);
    }
    double sum = 0;
    for (const auto& t : top) sum += g::Area(t);
    const double united = g::Area(g::Union(top));
    if (sum - united > kOverlapArea)
      throw InputError(fmt::format("{}: slots: cavity openings at depth {:.1f} mm run into each other with a {:.1f} mm draft; "
                                   "move the slots apart or reduce draft_mm",
                                   KitContext(kit), d[k] * 1e3, kit.draft * 1e3));
    for (const g::Ring& ring : g::ApproximateConvexDecomposition(g::Difference({plate}, top), kPlateSliver))
      pieces.push_back(Prism(ring, z0, z1));
    // Walls: wedges between the bottom ring and its mitred top ring, one per run of edges.
    auto add_wedges = [&](const g::Ring& b, const g::Ring& t) {
      F2F_CHECK(t.size() == b.size(), "mitred offset keeps the vertex count");
      for (const auto& [first, last] : WallRuns(b, t)) {
        ConvexPiece piece;
        const size_t n = b.size();
        for (size_t k = first; k != (last + 1) % n; k = (k + 1) % n) {
          piece.push_back({b[k].x(), b[k].y(), z0});
          piece.push_back({t[k].x(), t[k].y(), z0});
          piece.push_back({t[k].x(), t[k].y(), z1});
        }
        piece.push_back({b[(last + 1) % n].x(), b[(last + 1) % n].y(), z0});
        piece.push_back({t[(last + 1) % n].x(), t[(last + 1) % n].y(), z0});
        piece.push_back({t[(last + 1) % n].x(), t[(last + 1) % n].y(), z1});
        if (WedgeArea(b, t, first, last) * (z1 - z0) / 2 >= kMinPieceVolume) pieces.push_back(std::move(piece));
      }
    };
    if (kit.draft > 0) {
      for (size_t i = 0; i < bottom.size(); ++i) {
        add_wedges(bottom[i].outer, top[i].outer);
        for (size_t h = 0; h < bottom[i].holes.size(); ++h) add_wedges(bottom[i].holes[h], top[i].holes[h]);
      }
    }
    previous_top = top;
  }
  return pieces;
}

}  // namespace form2fit::kits
