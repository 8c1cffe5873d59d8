// matgraph — render/trace/tessellation.h
// How much geometry each object's height map needs for one camera and image: "model no more than a scene
// needs". A displaced object is tessellated to its projected size (about one displaced vertex per pixel
// where it is nearest the camera, never finer than the height map's texels); an object whose relief is
// below a pixel on screen is normal-mapped instead, which looks the same there at a fraction of the cost.
#pragma once

#include <cstddef>
#include <string>

#include "render/material.h"
#include "render/meso.h"
#include "render/trace/mesh.h"

namespace matgraph::render::trace {

struct Camera;

/// What one object's height map became: the treatment, the tessellation level and the figures it was
/// chosen from. The path tracer reports one per object (RenderResult::objects, the EXR header, the CLI).
struct ObjectGeometry {
    std::string name;
    MesoMode meso = MesoMode::flat;  ///< displacement, normal (mapped normals only) or flat (as modelled)
    int level = 1;                   ///< each triangle split into level^2 (1 = as modelled)
    size_t triangles = 0;            ///< triangles traced for the object
    float relief_px = 0.f;  ///< the height map's peak-to-peak relief on screen, nearest point, pixels
    float edge_px = 0.f;    ///< the longest triangle edge on screen before tessellation, pixels
    /// The level at which a sub-edge spans one height texel (the cap); 0 when the object was not planned
    /// (no height map, or displacement not requested).
    int texel_level = 0;
    std::string reason;     ///< why, in a few words ("relief below a pixel", "forced level", ...)
};

/// The smallest relief (pixels on screen) that is displaced under automatic tessellation; below it the
/// height map only bends the shading normals.
inline constexpr float kMinDisplacedReliefPx = 1.f;

/// Plans one object's geometry for `requested` (the render's meso mode), a camera and a full image of
/// `width` x `height` pixels. With displacement requested and `forced_level` 0, the level is the
/// longest on-screen edge in pixels (each triangle's edge over its nearest vertex's pixel footprint, all
/// triangles: the object also shows in shadows and reflections), capped by the height map's texels along
/// the longest UV edge and by a budget of about 4 M triangles; when the relief is below
/// kMinDisplacedReliefPx the object is normal-mapped (meso normal, level 1). A `forced_level` > 0 is used
/// as it is. Objects without a height map (constant), or with meso flat or normal requested, are as
/// modelled. Tiles and sample ranges of one image plan alike (the plan depends on the full image only).
ObjectGeometry plan_object_geometry(const std::string& name, const TriMesh& mesh, const Material& material,
                                    const Camera& camera, int width, int height, MesoMode requested,
                                    int forced_level);

/// The displacement distance of the height map, in object units: depth x the texture's width on `mesh`.
/// A vertex moves by amount x (h - 0.5) along its normal.
double displacement_amount(const TriMesh& mesh, const Material& material);

/// One line for logs: "cloth: displaced, level 12 (1.3 M triangles), relief 6.2 px, edges 11.4 px".
std::string describe(const ObjectGeometry& g);

}  // namespace matgraph::render::trace
