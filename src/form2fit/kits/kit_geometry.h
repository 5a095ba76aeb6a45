#pragma once
/// The solid plate of a kit as convex pieces, with its cavities cut out (DESIGN.md, "The simulated
/// cell"): cavities are the object footprints plus clearance at their floor and open up by the
/// kit's draft towards their top, so a slightly misaligned object slides in along the chamfer and
/// a badly misaligned one rests on the rim.
///
/// Construction, for depths d_0 > d_1 > ... of the kit's slots: a base slab under the deepest
/// floor, then one band per depth. In band k the hole at the band's bottom is the union of the
/// floor outlines of every cavity at least d_k deep (and the previous band's top opening, so there
/// is no overhang); its top opening is that hole offset by the draft with mitred corners, vertex
/// for vertex. The band's solid is the plate minus the top opening (convex prisms) plus one wedge
/// per hole edge filling the ring between bottom and top outlines, whose slanted face is the wall.

#include <vector>

#include <Eigen/Core>

#include "form2fit/kits/kit_model.h"

namespace form2fit::kits {

/// A convex collision piece as points in K (MuJoCo takes the hull).
using ConvexPiece = std::vector<Eigen::Vector3d>;

/// Builds the plate pieces. @throws InputError "KIT: slots: ..." when the drafted openings cross
/// each other or themselves (cavities too close for the draft).
std::vector<ConvexPiece> BuildPlatePieces(const KitModel& kit);

}  // namespace form2fit::kits
