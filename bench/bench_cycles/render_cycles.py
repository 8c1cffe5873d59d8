# matgraph — bench/bench_cycles/render_cycles.py
# Renders the bench_trace matched scene with Blender's Cycles, headless:
#   blender -b --factory-startup -P render_cycles.py -- PARAMS.json
# PARAMS.json (written by bench_trace) holds the OBJ files with their materials (diffuse colour; with
# "roughness", a GGX Glossy BSDF of that colour; "emission": an emitter of that radiance), the camera, one quad
# area light, a constant environment, the image size, spp, bounces, threads and the output paths. Scene
# coordinates are matgraph's (+y up) and are converted to Blender's (+z up) here: (x, y, z) -> (x, -z, y).
# No denoising, no adaptive sampling, box pixel filter; the render time is written to a JSON file.
import json
import math
import sys
import time

import bpy
from mathutils import Matrix, Vector

params = json.load(open(sys.argv[sys.argv.index("--") + 1]))


def to_blender(v):
    return Vector((v[0], -v[2], v[1]))


scene = bpy.context.scene
for obj in list(bpy.data.objects):
    bpy.data.objects.remove(obj, do_unlink=True)

for i, item in enumerate(params["objects"]):
    before = set(bpy.data.objects)
    if hasattr(bpy.ops.wm, "obj_import"):
        bpy.ops.wm.obj_import(filepath=item["obj"], forward_axis="NEGATIVE_Z", up_axis="Y")
    else:
        bpy.ops.import_scene.obj(filepath=item["obj"], axis_forward="-Z", axis_up="Y")
    mat = bpy.data.materials.new("diffuse%d" % i)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out = nodes.new("ShaderNodeOutputMaterial")
    if "emission" in item:
        # Mesh emission: radiance = strength (Cycles' area and point lights have their own power units).
        bsdf = nodes.new("ShaderNodeEmission")
        bsdf.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        bsdf.inputs["Strength"].default_value = item["emission"]
        mat.node_tree.links.new(bsdf.outputs["Emission"], out.inputs["Surface"])
    elif "roughness" in item:
        # GGX without Fresnel, alpha = roughness^2: matgraph's MaterialSlot::ggx_alpha (render/ggx.h).
        bsdf = nodes.new("ShaderNodeBsdfGlossy")
        bsdf.distribution = "GGX"
        bsdf.inputs["Color"].default_value = (*item["diffuse"], 1.0)
        bsdf.inputs["Roughness"].default_value = item["roughness"]
        mat.node_tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    else:
        bsdf = nodes.new("ShaderNodeBsdfDiffuse")
        bsdf.inputs["Color"].default_value = (*item["diffuse"], 1.0)
        bsdf.inputs["Roughness"].default_value = 0.0
        mat.node_tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    for obj in set(bpy.data.objects) - before:
        obj.data.materials.clear()
        obj.data.materials.append(mat)
        for poly in obj.data.polygons:
            poly.use_smooth = True
        # Smooth shading from Blender's own vertex normals, not the OBJ's vn as custom split normals: with
        # the imported custom normals (auto smooth on), Cycles 3.4 rendered the sphere under the quad light
        # 10% darker than the closed form (bench_trace --isolate, sphere_quad_direct: 0.899), with its own
        # smooth normals it matches (1.000), as does a Blender UV sphere primitive. On these meshes (sphere:
        # vn = the exact normal, cloth: area-weighted) both normals agree to well under a degree.
        obj.data.use_auto_smooth = bool(params.get("custom_normals", False))
        # Cycles moves a shadow ray's origin from a flat facet towards the smooth surface its normals
        # describe (Hanika's shadow-terminator fix, on by default at 0.1 in 3.4), which lights the shadowed
        # side of a low-poly mesh more than its true geometry does. matgraph traces the true facets.
        obj.cycles.shadow_terminator_geometry_offset = 0.0
        obj.cycles.shadow_terminator_offset = 0.0

# Camera.
cam_data = bpy.data.cameras.new("cam")
cam_data.sensor_fit = "VERTICAL"
cam_data.angle_y = math.radians(params["camera"]["fov"])
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
pos = to_blender(params["camera"]["position"])
look = to_blender(params["camera"]["look_at"])
cam.location = pos
cam.rotation_mode = "QUATERNION"
cam.rotation_quaternion = (look - pos).to_track_quat("-Z", "Y")
scene.camera = cam

# Quad area light (optional: "light": null leaves it out): corner + s*edge1 + t*edge2, emitting towards
# cross(edge1, edge2). Blender's area light emits along its local -Z, with local X and Y along the sides.
q = params.get("light")
if q:
    e1, e2 = to_blender(q["edge1"]), to_blender(q["edge2"])
    n = e1.cross(e2).normalized()
    light_data = bpy.data.lights.new("area", "AREA")
    light_data.shape = "RECTANGLE"
    light_data.size = e1.length
    light_data.size_y = e2.length
    area = e1.length * e2.length
    # A Lambertian emitter of radiance L and area A emits pi * L * A watts, but Cycles (3.4) gives an area
    # light of power P the radiance P / (4 A), not P / (pi A): measured by bench_trace --isolate, a floor
    # under the quad rendered with energy = pi * L * A came out at pi/4 = 0.785 of the closed-form
    # irradiance. So the energy that makes radiance L is 4 * L * A.
    light_data.energy = 4.0 * q["radiance"] * area * params.get("light_power_scale", 1.0)
    light_data.color = (1.0, 1.0, 1.0)
    light = bpy.data.objects.new("area", light_data)
    light.location = to_blender(q["corner"]) + 0.5 * e1 + 0.5 * e2
    x, z = e1.normalized(), -n
    y = z.cross(x)
    light.rotation_mode = "QUATERNION"
    light.rotation_quaternion = Matrix((x, y, z)).transposed().to_quaternion()
    scene.collection.objects.link(light)

# Constant environment, or a lat-long map ("environment_map", an EXR in matgraph's mapping).
world = bpy.data.worlds.new("world")
world.use_nodes = True
bg = world.node_tree.nodes["Background"]
env = params.get("environment") or [0.0, 0.0, 0.0]  # null = black world
bg.inputs["Color"].default_value = (*env, 1.0)
bg.inputs["Strength"].default_value = 1.0
if params.get("environment_map"):
    tree = world.node_tree
    tex = tree.nodes.new("ShaderNodeTexEnvironment")
    tex.image = bpy.data.images.load(params["environment_map"])
    tex.image.colorspace_settings.name = "Non-Color"  # linear radiance as written
    tex.interpolation = "Closest"  # matgraph reads the nearest texel, the function its sampler draws from
    tex.projection = "EQUIRECTANGULAR"
    # matgraph's u is 0.5 + atan2(x, -z) / 2 pi in its +y-up frame; Cycles' is 0.5 - atan2(y, x) / 2 pi in
    # Blender's +z-up one: the same sense, a quarter turn apart, which the mapping's turn about z undoes.
    coord = tree.nodes.new("ShaderNodeTexCoord")
    mapping = tree.nodes.new("ShaderNodeMapping")
    mapping.vector_type = "VECTOR"
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(params.get("environment_map_turn_deg", -90.0)))
    tree.links.new(coord.outputs["Generated"], mapping.inputs["Vector"])
    tree.links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    tree.links.new(tex.outputs["Color"], bg.inputs["Color"])
    world.cycles.sampling_method = "MANUAL"
    world.cycles.sample_map_resolution = 2048
scene.world = world

# Cycles settings matched to matgraph's: path tracing with NEE + MIS, no denoising, no adaptive sampling.
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = params["spp"]
scene.cycles.use_adaptive_sampling = False
scene.cycles.use_denoising = False
scene.cycles.max_bounces = params["max_bounces"]
scene.cycles.diffuse_bounces = params["max_bounces"]
# Glossy paths as matgraph traces them: every bounce may be glossy, glossy after diffuse is kept (Cycles'
# "caustics" filter would drop it) and not blurred ("filter glossy"). Scenes without glossy surfaces are
# unaffected.
scene.cycles.glossy_bounces = params["max_bounces"]
scene.cycles.transmission_bounces = 0
scene.cycles.transparent_max_bounces = 0
scene.cycles.caustics_reflective = True
scene.cycles.caustics_refractive = False
scene.cycles.blur_glossy = 0.0
scene.cycles.sample_clamp_direct = 0.0
scene.cycles.sample_clamp_indirect = 0.0
scene.cycles.pixel_filter_type = "BOX"
scene.cycles.filter_width = 1.0
scene.cycles.seed = params.get("seed", 0)
if hasattr(scene.cycles, "use_light_tree"):
    scene.cycles.use_light_tree = False
scene.render.threads_mode = "FIXED"
scene.render.threads = params["threads"]
scene.render.resolution_x = params["width"]
scene.render.resolution_y = params["height"]
scene.render.resolution_percentage = 100
scene.render.use_persistent_data = False
scene.view_settings.view_transform = "Standard"
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"
scene.render.image_settings.color_mode = "RGB"
scene.render.filepath = params["output"]

t0 = time.perf_counter()
bpy.ops.render.render(write_still=True)
seconds = time.perf_counter() - t0
json.dump({"seconds": seconds, "blender": bpy.app.version_string}, open(params["timing"], "w"))
print("cycles: %d spp in %.3f s" % (params["spp"], seconds))
