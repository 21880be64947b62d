"""Independent cross-check renderer: EUR pallets in a rack, path traced by Blender's Cycles.

Run with Blender's own Python (not in CI):

    blender -b --factory-startup -P scripts/blender_crosscheck.py -- \
        --model MODEL.json --out DIR --frames N --seed S [--side short|long|both] [--samples K]

MODEL.json is what `pallet model --json` prints (the EPAL parts in body coordinates and, per
side, body_from_pallet). Nothing else is taken from the project: the rack, the wood, the lamps
and the cameras are built here, so a frame is an independent test of the localizer. Each frame
goes to DIR/frame_NNN with left.png and right.png (8-bit grey), rig.yaml (a rectified rig in the
OpenCV FileStorage layout of WriteStereoRig) and truth.json (the layout of TruthJson), which
`pallet locate` and ReadRenderedFrame read.

Frames: the rectified left camera (OpenCV: x right, y down, z forward, metres) is the scene
frame of the truth; Blender's world is that frame turned so that +Z is up (see WORLD_FROM_CV).
"""

import argparse
import json
import math
import os
import random
import sys
import time

import _cycles  # Blender's Cycles module: tells which denoisers this build has
import bpy
from mathutils import Euler, Matrix, Vector

# --- Operating envelope and cameras (SPEC §4) ----------------------------------------------

BASELINE_M = 0.120
# Per side: image size, focal length in pixels, nominal camera-to-face distance.
RIGS = {
    "short": {"width": 1280, "height": 720, "focal_px": 700.0, "distance_m": 0.950},
    "long": {"width": 1920, "height": 1080, "focal_px": 1400.0, "distance_m": 1.350},
}
# Misplacement of the pallet in the rack, half-ranges of uniform draws.
LATERAL_M = 0.025
VERTICAL_M = 0.020
DEPTH_M = 0.020
YAW_DEG = 2.0

# --- The rack, in the rack frame (the nominal pallet frame: x right, y down, z into the slot) --

BEAM_HEIGHT_M = 0.12  # a box-section pallet beam
BEAM_DEPTH_M = 0.05
BEAM_SETBACK_M = 0.05  # the face overhangs the front beam by this much
BAY_HALF_WIDTH_M = 1.5  # the beams run this far to each side of the slot centre
UPRIGHT_WIDTH_M = 0.10
UPRIGHT_DEPTH_M = 0.08
UPRIGHT_GAP_RANGE_M = (0.15, 0.35)  # from the face's side edge to the upright
UPRIGHT_TOP_Y_M = -3.0  # the uprights reach 3 m above the slot, out of every view
BACK_WALL_DISTANCE_M = 1.6  # from the face plane to the concrete wall
FLOOR_BELOW_BEAM_RANGE_M = (0.35, 1.0)
SLAB_THICKNESS_M = 0.2
FAR_EXTENT_M = 15.0  # half-size of the floor and the wall: beyond every view

# --- Lamps (Cycles watts; chosen so that the face lands mid-grey with the Standard view) ------

TRUCK_LAMP_POSITION_CV = (0.25, -0.15, 0.0)  # beside and above the left camera, metres
TRUCK_LAMP_WATTS_RANGE = (15.0, 35.0)
TRUCK_LAMP_RADIUS_M = 0.03
CEILING_HEIGHT_M = 3.0  # above the camera
CEILING_AHEAD_OF_FACE_M = 0.45
CEILING_LAMP_SIZE_M = 1.2
CEILING_WATTS_RANGE = (40.0, 150.0)
WORLD_STRENGTH = 0.02  # a dim ambient from the hall

# Blender's world from the OpenCV camera frame: x stays, camera z (forward) becomes world +Y,
# camera y (down) becomes world -Z (so world +Z is up).
WORLD_FROM_CV = Matrix(((1, 0, 0, 0), (0, 0, 1, 0), (0, -1, 0, 0), (0, 0, 0, 1)))
# A Blender camera looks down its local -Z with +Y up; an OpenCV camera looks down +z with y
# down. This maps the Blender camera's local axes into the OpenCV camera's.
CV_FROM_BLENDER_CAMERA = Matrix(((1, 0, 0, 0), (0, -1, 0, 0), (0, 0, -1, 0), (0, 0, 0, 1)))
SENSOR_WIDTH_MM = 36.0  # arbitrary: the lens is set from it so that f_px is exact

AXES = "XYZ"


def parse_args():
    """The options after Blender's `--`."""
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser(prog="blender_crosscheck.py", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", required=True, help="JSON from `pallet model --json`")
    parser.add_argument("--out", required=True, help="output folder (frame_NNN inside)")
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--side", choices=["short", "long", "both"], default="both")
    parser.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel")
    parser.add_argument("--first", type=int, default=0, help="index of the first frame")
    parser.add_argument("--wood", choices=["rich", "grain"], default="rich",
                        help="rich: rings, fibres, pores, knots and dirt; grain: the rings and the "
                             "fibre streaks only, the texture running along each board")
    args = parser.parse_args(argv)
    if args.frames < 1 or args.samples < 1 or args.first < 0:
        parser.error("--frames and --samples must be positive, --first not negative")
    return args


# --- Small geometry helpers ------------------------------------------------------------------


def matrix_from_rows(rows):
    """A mathutils 4x4 matrix from 4 rows of 4 numbers."""
    return Matrix([list(map(float, row)) for row in rows])


def translation(x, y, z):
    return Matrix.Translation(Vector((x, y, z)))


def rotation_y_deg(angle_deg):
    """Rotation about y (the pallet frame's down axis): the yaw of SPEC §2."""
    return Matrix.Rotation(math.radians(angle_deg), 4, "Y")


def yaw_pitch_roll_deg(m):
    """Angles of R = Ry(yaw) Rx(pitch) Rz(roll), as the project's YawPitchRollFromRotation."""
    pitch = math.asin(max(-1.0, min(1.0, -m[1][2])))
    yaw = math.atan2(m[0][2], m[2][2])
    roll = math.atan2(m[1][0], m[1][1])
    return math.degrees(yaw), math.degrees(pitch), math.degrees(roll)


def project(rig, point):
    """Pixel coordinates (pixel centres at integers) of a camera-frame point."""
    x, y, z = point
    return (rig["focal_px"] * x / z + rig["cx"], rig["focal_px"] * y / z + rig["cy"])


# --- The scene graph -------------------------------------------------------------------------


def clear_scene():
    """Removes every object and data-block a previous frame (or the startup file) left."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.lights,
                       bpy.data.cameras, bpy.data.worlds, bpy.data.node_groups):
        for block in list(collection):
            collection.remove(block)


def add_box(name, size, world_from_box, material):
    """A box of `size` (metres along its local x, y, z) centred on its object origin."""
    hx, hy, hz = (s / 2 for s in size)
    vertices = [(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    # Vertex i has bit 2 for +x, bit 1 for +y, bit 0 for +z; faces wound outwards.
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(vertices, [], faces)
    mesh.update()
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    obj.matrix_world = world_from_box
    bpy.context.scene.collection.objects.link(obj)
    return obj


def add_extent(name, lo, hi, world_from_frame, material):
    """An axis-aligned box from corner `lo` to corner `hi` in some frame (metres)."""
    size = [h - l for l, h in zip(lo, hi)]
    centre = [(h + l) / 2 for l, h in zip(lo, hi)]
    return add_box(name, size, world_from_frame @ translation(*centre), material)


# --- Materials (procedural node textures) ------------------------------------------------------


def new_material(name):
    """A node material holding only a Principled BSDF wired to the output."""
    material = bpy.data.materials.new(name)
    material.use_nodes = True
    nodes = material.node_tree.nodes
    bsdf = nodes.get("Principled BSDF")
    bsdf.inputs["Specular"].default_value = 0.25
    return material, material.node_tree, bsdf


def link(tree, output, node_input):
    tree.links.new(output, node_input)


def mix(tree, blend_type, factor, a, b):
    """A MixRGB node; `a` and `b` are sockets or RGBA tuples, `factor` a socket or a number."""
    node = tree.nodes.new("ShaderNodeMixRGB")
    node.blend_type = blend_type
    for socket, value in ((node.inputs["Fac"], factor), (node.inputs["Color1"], a),
                          (node.inputs["Color2"], b)):
        if isinstance(value, bpy.types.NodeSocket):
            link(tree, value, socket)
        else:
            socket.default_value = value
    return node.outputs["Color"]


def noise(tree, vector, scale, detail, roughness=0.5):
    """A Noise Texture's factor output at `vector` (a socket)."""
    node = tree.nodes.new("ShaderNodeTexNoise")
    node.inputs["Scale"].default_value = scale
    node.inputs["Detail"].default_value = detail
    node.inputs["Roughness"].default_value = roughness
    link(tree, vector, node.inputs["Vector"])
    return node.outputs["Fac"]


def mapping(tree, vector, scale=(1.0, 1.0, 1.0), rotation=(0.0, 0.0, 0.0),
            location=(0.0, 0.0, 0.0)):
    """A Mapping node (point): rotation (Euler XYZ, radians) @ (scale * vector) + location."""
    node = tree.nodes.new("ShaderNodeMapping")
    node.inputs["Scale"].default_value = scale
    node.inputs["Rotation"].default_value = rotation
    node.inputs["Location"].default_value = location
    link(tree, vector, node.inputs["Vector"])
    return node.outputs["Vector"]


def mapped_coordinates(tree, scale, location=(0.0, 0.0, 0.0)):
    """The object's own coordinates (metres, box-centred), scaled per axis, then offset."""
    coordinates = tree.nodes.new("ShaderNodeTexCoord")
    return mapping(tree, coordinates.outputs["Object"], scale, location=location), coordinates


def color_ramp(tree, factor, stops):
    """A Color Ramp of (position, RGBA) stops driven by `factor`."""
    node = tree.nodes.new("ShaderNodeValToRGB")
    elements = node.color_ramp.elements
    while len(elements) < len(stops):
        elements.new(0.5)
    for element, (position, color) in zip(elements, stops):
        element.position = position
        element.color = color
    link(tree, factor, node.inputs["Fac"])
    return node.outputs["Color"]


def rgba(rgb):
    return (rgb[0], rgb[1], rgb[2], 1.0)


def scaled_rgb(rgb, factor):
    return tuple(min(1.0, c * factor) for c in rgb)


def wood_material(name, size, grain_axis, rng, grain_only=False):
    """Wood for one part of `size` (metres), its fibres along local axis `grain_axis`.

    With `grain_only`, the rings and fibre streaks alone: no pores, knots or dirt, so that a
    board's texture runs along it (the case that made the long side's deck boards lose their
    disparity).

    Growth rings are a Wave Texture in ring mode about an axis near the grain axis (a board is
    never cut quite parallel to the log, so the rings cross its faces in long arches), around a
    log centre outside the part, wobbled by noise stretched along the fibres. Fibre streaks are
    a noise stretched along the grain, pores a fine isotropic noise, knots the dark cores of a
    sparse Voronoi texture, dirt a noise at two scales; the end grain (faces across the fibres)
    is darker. Colour, ring spacing, contrast, knots and dirt are drawn per part.
    """
    material, tree, bsdf = new_material(name)
    # Wood tones: a light, slightly yellow-brown base (linear reflectance), per part.
    hue_shift = rng.uniform(-0.04, 0.04)
    lightness = rng.uniform(0.30, 0.62)
    base = (lightness * (1.0 + hue_shift), lightness * 0.78, lightness * (0.50 - hue_shift))
    contrast = rng.uniform(0.30, 0.60)  # how much darker the late wood of each ring is
    late = scaled_rgb(base, 1.0 - contrast)
    coordinates = tree.nodes.new("ShaderNodeTexCoord")
    local = coordinates.outputs["Object"]  # metres, centred on the part

    # The log: its centre off the part, in the plane across the fibres, and its axis tilted by
    # a few degrees from the grain axis about one of the other two.
    across = [a for a in range(3) if a != grain_axis]
    log_centre = Vector((0.0, 0.0, 0.0))
    for axis in across:
        log_centre[axis] = rng.choice((-1, 1)) * (size[axis] / 2 + rng.uniform(0.02, 0.15))
    tilt = [0.0, 0.0, 0.0]
    tilt[rng.choice(across)] = math.radians(rng.uniform(1.0, 5.0)) * rng.choice((-1, 1))
    tilt_matrix = Euler(tilt, "XYZ").to_matrix()
    in_log = mapping(tree, local, rotation=tilt, location=-(tilt_matrix @ log_centre))
    # Stretched along the fibres, so that the noise that wobbles the rings changes slowly there
    # (the rings' distance from the axis does not depend on this coordinate).
    stretch = [1.0, 1.0, 1.0]
    stretch[grain_axis] = 0.08
    rings = tree.nodes.new("ShaderNodeTexWave")
    rings.wave_type = "RINGS"
    rings.rings_direction = AXES[grain_axis]
    rings.wave_profile = "SAW"
    # A ring is 2*pi/20 texture units wide in Cycles' wave texture: 3-9 mm growth rings.
    ring_width_m = rng.uniform(0.003, 0.009)
    rings.inputs["Scale"].default_value = (2 * math.pi / 20) / ring_width_m
    rings.inputs["Distortion"].default_value = rng.uniform(2.0, 8.0)
    rings.inputs["Detail"].default_value = 3.0
    rings.inputs["Detail Scale"].default_value = rng.uniform(0.5, 2.0)
    link(tree, mapping(tree, in_log, scale=stretch), rings.inputs["Vector"])
    color = color_ramp(tree, rings.outputs["Fac"],
                       [(0.0, rgba(base)), (rng.uniform(0.55, 0.8), rgba(base)), (1.0, rgba(late))])

    def multiply_by(factor_socket, stops):
        """Multiplies the colour so far by a grey ramp of `factor_socket`."""
        return mix(tree, "MULTIPLY", 1.0, color,
                   color_ramp(tree, factor_socket, [(p, (g, g, g, 1.0)) for p, g in stops]))

    # Fibre streaks: about 3 mm across, 20-40 cm along the grain.
    fibre_scale = [300.0, 300.0, 300.0]
    fibre_scale[grain_axis] = rng.uniform(2.5, 5.0)
    offset = [rng.uniform(0, 100) for _ in range(3)]  # a different patch of noise per part
    fibres = noise(tree, mapping(tree, local, fibre_scale, location=offset), 1.0, 3.0, 0.6)
    color = multiply_by(fibres, [(0.25, 0.7), (0.75, 1.25)])

    if grain_only:
        return finish_wood(tree, bsdf, coordinates, color, grain_axis, rng, material)

    # Pores and torn fibres of rough-sawn wood: a fine isotropic noise, about 3 mm.
    pores = noise(tree, mapping(tree, local, location=offset), 300.0, 2.0)
    pore_contrast = rng.uniform(0.12, 0.25)
    color = multiply_by(pores, [(0.3, 1.0 - pore_contrast), (0.7, 1.0 + pore_contrast)])

    # Knots: a few dark cores, 6-15 mm across, slightly drawn out along the grain.
    knot_scale = [1.0, 1.0, 1.0]
    knot_scale[grain_axis] = 0.6
    voronoi = tree.nodes.new("ShaderNodeTexVoronoi")
    voronoi.voronoi_dimensions = "3D"
    voronoi.feature = "F1"
    knots_per_m = 8.0  # Voronoi cells per metre: about two knots on a deck board's face
    voronoi.inputs["Scale"].default_value = knots_per_m
    link(tree, mapping(tree, local, knot_scale, location=offset), voronoi.inputs["Vector"])
    knot_radius = rng.uniform(0.006, 0.015) * knots_per_m  # in Voronoi units
    color = multiply_by(voronoi.outputs["Distance"],
                        [(0.0, 0.35), (0.6 * knot_radius, 0.5), (knot_radius, 1.0)])

    # Dirt and weathering: a soft mottling at two scales, stronger on some parts.
    for dirt_scale in (rng.uniform(4.0, 12.0), rng.uniform(30.0, 60.0)):
        dirt = noise(tree, mapping(tree, local, location=offset), dirt_scale, 4.0)
        color = multiply_by(dirt, [(0.35, 1.0 - rng.uniform(0.1, 0.35)), (0.65, 1.0)])

    return finish_wood(tree, bsdf, coordinates, color, grain_axis, rng, material)


def finish_wood(tree, bsdf, coordinates, color, grain_axis, rng, material):
    """The end grain (faces whose normal runs along the fibres) darker, and the BSDF's inputs."""
    split = tree.nodes.new("ShaderNodeSeparateXYZ")
    link(tree, coordinates.outputs["Normal"], split.inputs["Vector"])
    along = tree.nodes.new("ShaderNodeMath")
    along.operation = "ABSOLUTE"
    link(tree, split.outputs[grain_axis], along.inputs[0])
    end_grain_darkening = rng.uniform(0.6, 0.85)
    color = mix(tree, "MULTIPLY", along.outputs["Value"], color,
                (end_grain_darkening,) * 3 + (1.0,))

    link(tree, color, bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = rng.uniform(0.7, 0.9)
    return material


def mottled_material(name, rgb, rng, speckle_scale, mottle_scale, speckle_contrast,
                     roughness):
    """A grey-ish surface (concrete, painted steel) with speckles and large mottling."""
    material, tree, bsdf = new_material(name)
    vector, _ = mapped_coordinates(tree, (1.0, 1.0, 1.0), [rng.uniform(0, 100)] * 3)
    speckle = noise(tree, vector, speckle_scale, 3.0, 0.65)
    mottle = noise(tree, vector, mottle_scale, 3.0)
    low, high = 1.0 - speckle_contrast, 1.0 + speckle_contrast
    speckle_color = color_ramp(tree, speckle, [(0.3, rgba(scaled_rgb(rgb, low))),
                                               (0.7, rgba(scaled_rgb(rgb, high)))])
    mottle_color = color_ramp(tree, mottle, [(0.3, (0.8, 0.8, 0.8, 1)), (0.7, (1, 1, 1, 1))])
    link(tree, mix(tree, "MULTIPLY", 1.0, speckle_color, mottle_color),
         bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = roughness
    return material


def concrete(name, rng, lightness):
    tone = rng.uniform(0.9, 1.1) * lightness
    return mottled_material(name, (tone, tone * 0.98, tone * 0.94), rng, speckle_scale=150.0,
                            mottle_scale=2.0, speckle_contrast=0.35, roughness=0.95)


def rack_paint(name, rgb, rng):
    return mottled_material(name, rgb, rng, speckle_scale=60.0, mottle_scale=3.0,
                            speckle_contrast=0.08, roughness=0.45)


# --- The pallet, the rack, the lamps, the cameras ----------------------------------------------


def add_pallet(model, side, world_from_pallet, rng, grain_only=False):
    """The 20 parts of the model, each a wood box, placed by world_from_pallet."""
    body_from_pallet = matrix_from_rows(model["sides"][side]["body_from_pallet"])
    world_from_body = world_from_pallet @ body_from_pallet.inverted()
    # The body axis along which the camera looks at this face: the blocks' fibres run along
    # it so that their front faces show end grain.
    view_axis = max(range(3), key=lambda a: abs(body_from_pallet[a][2]))
    for part in model["parts"]:
        lo, hi = part["min"], part["max"]
        size = [h - l for l, h in zip(lo, hi)]
        if part["kind"] == "block":
            grain_axis = view_axis
        else:
            grain_axis = max(range(3), key=lambda a: size[a])  # boards: along their length
        name = "%s_%d" % (part["kind"], part["index"])
        add_extent(name, lo, hi, world_from_body,
                   wood_material(name, size, grain_axis, rng, grain_only))


def add_rack(width, underside_y, depth, world_from_rack, rng):
    """Front and rear beams under the slot, a front and a rear upright on either side of it,
    the floor and the back wall.

    The rack frame is the nominal pallet frame (face plane z = 0); `width` and `depth` are the
    face's and the pallet's, `underside_y` the pallet's underside, where the beams' tops are.
    """
    beam = rack_paint("beam_paint", (0.75, 0.22, 0.03), rng)  # safety orange
    upright = rack_paint("upright_paint", (0.05, 0.15, 0.45), rng)  # steel blue
    for name, z in (("front_beam", BEAM_SETBACK_M),
                    ("rear_beam", depth - BEAM_SETBACK_M - BEAM_DEPTH_M)):
        add_extent(name, (-BAY_HALF_WIDTH_M, underside_y, z),
                   (BAY_HALF_WIDTH_M, underside_y + BEAM_HEIGHT_M, z + BEAM_DEPTH_M),
                   world_from_rack, beam)
    floor_y = underside_y + rng.uniform(*FLOOR_BELOW_BEAM_RANGE_M)
    gap = rng.uniform(*UPRIGHT_GAP_RANGE_M)
    for sign in (-1.0, 1.0):
        inner = sign * (width / 2 + gap)
        outer = sign * (width / 2 + gap + UPRIGHT_WIDTH_M)
        for end, z in (("front", BEAM_SETBACK_M), ("rear", depth - BEAM_SETBACK_M)):
            add_extent("upright_%s_%+d" % (end, sign),
                       (min(inner, outer), UPRIGHT_TOP_Y_M, z - UPRIGHT_DEPTH_M / 2),
                       (max(inner, outer), floor_y, z + UPRIGHT_DEPTH_M / 2),
                       world_from_rack, upright)
    add_extent("floor", (-FAR_EXTENT_M, floor_y, -FAR_EXTENT_M),
               (FAR_EXTENT_M, floor_y + SLAB_THICKNESS_M, FAR_EXTENT_M), world_from_rack,
               concrete("floor_concrete", rng, 0.35))
    add_extent("back_wall", (-FAR_EXTENT_M, -FAR_EXTENT_M, BACK_WALL_DISTANCE_M),
               (FAR_EXTENT_M, floor_y, BACK_WALL_DISTANCE_M + SLAB_THICKNESS_M),
               world_from_rack, concrete("wall_concrete", rng, 0.45))


def add_lamps(face_distance, rng):
    """A truck lamp beside the camera and an area light in the ceiling, random strengths."""
    truck = bpy.data.lights.new("truck_lamp", "POINT")
    truck.energy = rng.uniform(*TRUCK_LAMP_WATTS_RANGE)
    truck.shadow_soft_size = TRUCK_LAMP_RADIUS_M
    truck_object = bpy.data.objects.new("truck_lamp", truck)
    truck_object.matrix_world = WORLD_FROM_CV @ translation(*TRUCK_LAMP_POSITION_CV)
    bpy.context.scene.collection.objects.link(truck_object)

    ceiling = bpy.data.lights.new("ceiling", "AREA")
    ceiling.energy = rng.uniform(*CEILING_WATTS_RANGE)
    ceiling.size = CEILING_LAMP_SIZE_M
    ceiling_object = bpy.data.objects.new("ceiling", ceiling)
    # An area light shines down its local -Z, which is world down without a rotation.
    ceiling_object.location = (WORLD_FROM_CV @ Vector(
        (rng.uniform(-0.3, 0.3), -CEILING_HEIGHT_M, face_distance - CEILING_AHEAD_OF_FACE_M)))
    bpy.context.scene.collection.objects.link(ceiling_object)

    world = bpy.data.worlds.new("hall")
    world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (1, 1, 1, 1)
    background.inputs["Strength"].default_value = WORLD_STRENGTH
    bpy.context.scene.world = world


def add_camera(name, rig, x_in_left_m):
    """A pinhole camera at x_in_left_m along the left camera's x, axes parallel to it.

    With sensor_fit HORIZONTAL the focal length in pixels is lens / sensor_width * width, so the
    lens is set from f_px; no shift, so the principal point is the image centre, which is
    ((width - 1) / 2, (height - 1) / 2) with pixel centres at integers.
    """
    camera = bpy.data.cameras.new(name)
    camera.type = "PERSP"
    camera.sensor_fit = "HORIZONTAL"
    camera.sensor_width = SENSOR_WIDTH_MM
    camera.lens_unit = "MILLIMETERS"
    camera.lens = rig["focal_px"] * SENSOR_WIDTH_MM / rig["width"]
    camera.shift_x = camera.shift_y = 0.0
    camera.clip_start = 0.01
    camera.clip_end = 100.0
    obj = bpy.data.objects.new(name, camera)
    obj.matrix_world = WORLD_FROM_CV @ translation(x_in_left_m, 0, 0) @ CV_FROM_BLENDER_CAMERA
    bpy.context.scene.collection.objects.link(obj)
    return obj


# --- Render settings and output ----------------------------------------------------------------


def configure_render(rig, samples):
    """Cycles on the CPU, grey 8-bit PNG, the Standard view (no filmic tone curve).

    Returns whether the denoiser is on (Debian's Blender 3.4 is built without one).
    """
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_adaptive_sampling = False  # the same samples in both views
    # A few bounces are plenty for a diffuse scene and keep the noise down.
    scene.cycles.max_bounces = 4
    scene.cycles.diffuse_bounces = 1
    scene.cycles.glossy_bounces = 1
    scene.cycles.transmission_bounces = 0
    scene.cycles.transparent_max_bounces = 0
    denoise = bool(getattr(_cycles, "with_openimagedenoise", False))
    scene.cycles.use_denoising = denoise
    if denoise:
        scene.cycles.denoiser = "OPENIMAGEDENOISE"
    scene.render.resolution_x = rig["width"]
    scene.render.resolution_y = rig["height"]
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    scene.render.use_border = False
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    settings = scene.render.image_settings
    settings.file_format = "PNG"
    settings.color_mode = "BW"
    settings.color_depth = "8"
    settings.compression = 15
    return denoise


def render_view(camera, path, seed):
    """Renders one view; each view gets its own sampling seed, so that the path tracer's noise
    is independent between the two images, like a sensor's."""
    scene = bpy.context.scene
    scene.camera = camera
    scene.cycles.seed = seed
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def format_number(value):
    """Numbers as the project's JsonWriter writes them (%.10g, no -0, null if not finite)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return "null"
    if value == 0.0:
        value = 0.0
    return "%.10g" % value


def to_json(value):
    """One-line JSON in JsonWriter's layout: ", " between elements, ": " after keys."""
    if value is None:
        return "null"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{" + ", ".join("%s: %s" % (json.dumps(k), to_json(v))
                               for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(to_json(v) for v in value) + "]"
    return format_number(value)


def opencv_double(value):
    """A double as cv::FileStorage writes it: "700." when integral, else "%.16e"."""
    if value == int(value) and abs(value) < 1e9:
        return "%d." % int(value)
    return "%.16e" % value


def opencv_matrix(name, rows, cols, data):
    """One matrix in OpenCV FileStorage YAML (on one line: cv::FileStorage wraps long lines,
    which YAML readers do not need)."""
    header = "%s: !!opencv-matrix\n   rows: %d\n   cols: %d\n" % (name, rows, cols)
    if not data:
        return header + "   dt: u\n   data: []\n"
    text = ", ".join(opencv_double(float(v)) for v in data)
    return header + "   dt: d\n   data: [ %s ]\n" % text


def write_rig_yaml(path, rig):
    """The rectified rig (WriteStereoRig's keys): identical K, no distortion, R = I,
    T = (-baseline, 0, 0), and the identity rectification that such a rig gets."""
    f, cx, cy, b = rig["focal_px"], rig["cx"], rig["cy"], BASELINE_M
    k = [f, 0, cx, 0, f, cy, 0, 0, 1]
    identity = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    p1 = [f, 0, cx, 0, 0, f, cy, 0, 0, 0, 1, 0]
    p2 = [f, 0, cx, -f * b, 0, f, cy, 0, 0, 0, 1, 0]
    q = [1, 0, 0, -cx, 0, 1, 0, -cy, 0, 0, 0, f, 0, 0, 1 / b, 0]
    text = "%YAML:1.0\n---\n"
    text += "image_width: %d\nimage_height: %d\n" % (rig["width"], rig["height"])
    text += opencv_matrix("M1", 3, 3, k) + opencv_matrix("D1", 0, 0, [])
    text += opencv_matrix("M2", 3, 3, k) + opencv_matrix("D2", 0, 0, [])
    text += opencv_matrix("R", 3, 3, identity) + opencv_matrix("T", 3, 1, [-b, 0, 0])
    text += opencv_matrix("R1", 3, 3, identity) + opencv_matrix("R2", 3, 3, identity)
    text += opencv_matrix("P1", 3, 4, p1) + opencv_matrix("P2", 3, 4, p2)
    text += opencv_matrix("Q", 4, 4, q)
    with open(path, "w") as out:
        out.write(text)


def face_corners(rect):
    """Corners of a face rectangle in the pallet frame (z = 0), in TruthJson's order."""
    return [(rect["x_min"], rect["y_min"], 0.0), (rect["x_max"], rect["y_min"], 0.0),
            (rect["x_max"], rect["y_max"], 0.0), (rect["x_min"], rect["y_max"], 0.0)]


def truth_record(frame, model, camera_from_pallet, rig, scene_name, seed):
    """The truth.json of TruthJson: pose, angles, rectified camera, face and pockets."""
    record = {"scene": scene_name, "seed": seed, "frame": frame["index"],
              "pallet_present": frame["present"], "side": frame["side"]}
    if not frame["present"]:
        record["camera_from_pallet"] = None
        record["pockets"] = []
        return record
    side = model["sides"][frame["side"]]

    def to_camera(p):
        return list(camera_from_pallet @ Vector(p))

    m = camera_from_pallet
    yaw, pitch, roll = yaw_pitch_roll_deg(m)
    record["camera_from_pallet"] = [[m[r][c] for c in range(4)] for r in range(4)]
    record["position_mm"] = [v * 1000.0 for v in m.translation]
    record["yaw_deg"], record["pitch_deg"], record["roll_deg"] = yaw, pitch, roll
    record["rectified"] = {"focal_px": rig["focal_px"], "cx_px": rig["cx"], "cy_px": rig["cy"],
                           "baseline_m": BASELINE_M}
    corners = [to_camera(p) for p in face_corners(side["bounds"])]
    record["face_corners_px"] = [list(project(rig, c)) for c in corners]
    record["face_corners_camera_m"] = corners
    pockets = []
    for rect in side["pockets"]:
        pocket_corners = [to_camera(p) for p in face_corners(rect)]
        pixels = [project(rig, c) for c in pocket_corners]
        us, vs = [p[0] for p in pixels], [p[1] for p in pixels]
        centre = ((rect["x_min"] + rect["x_max"]) / 2, (rect["y_min"] + rect["y_max"]) / 2, 0.0)
        pockets.append({
            "center_camera_m": to_camera(centre),
            "corners_camera_m": pocket_corners,
            "corners_px": [list(p) for p in pixels],
            "rect_px": [min(us), min(vs), max(us) - min(us), max(vs) - min(vs)],
            "width_mm": rect["width"] * 1000.0,
            "height_mm": rect["height"] * 1000.0,
            "blocked": False,
        })
    record["pockets"] = pockets
    return record


# --- Frames ------------------------------------------------------------------------------------


def plan_frame(index, sides, rng):
    """Which side, whether a pallet is there, and its misplacement in the rack.

    Every third frame (2, 5, 8, ...) is an empty slot; the others alternate between the sides.
    """
    present = index % 3 != 2
    if len(sides) == 1:
        side = sides[0]
    elif present:
        side = sides[index % 3]  # frames 0, 3, 6, ...: short; 1, 4, 7, ...: long
    else:
        side = sides[(index // 3) % 2]  # the empty slots alternate between the sides
    return {
        "index": index,
        "side": side,
        "present": present,
        "lateral_m": rng.uniform(-LATERAL_M, LATERAL_M),
        "vertical_m": rng.uniform(-VERTICAL_M, VERTICAL_M),
        "depth_m": rng.uniform(-DEPTH_M, DEPTH_M),
        "yaw_deg": rng.uniform(-YAW_DEG, YAW_DEG),
    }


def render_frame(frame, model, args, out_dir):
    """Builds the scene of one frame, renders both views and writes its four files."""
    rng = random.Random("%d:%d" % (args.seed, frame["index"]))  # str seeds are stable
    side = model["sides"][frame["side"]]
    rig = dict(RIGS[frame["side"]])
    rig["cx"] = (rig["width"] - 1) / 2.0
    rig["cy"] = (rig["height"] - 1) / 2.0

    clear_scene()
    denoise = configure_render(rig, args.samples)
    # The rack stands at the nominal distance; the pallet rests on its beams, so a vertical
    # misplacement (the truck's lift error) moves the rack with it.
    camera_from_rack = translation(0.0, frame["vertical_m"], rig["distance_m"])
    camera_from_pallet = (camera_from_rack @ translation(frame["lateral_m"], 0.0, frame["depth_m"])
                          @ rotation_y_deg(frame["yaw_deg"]))
    if frame["present"]:
        add_pallet(model, frame["side"], WORLD_FROM_CV @ camera_from_pallet, rng,
                   args.wood == "grain")
    add_rack(side["width"], side["bounds"]["y_max"], side["depth"],
             WORLD_FROM_CV @ camera_from_rack, rng)
    add_lamps(rig["distance_m"], rng)
    left = add_camera("left", rig, 0.0)
    right = add_camera("right", rig, BASELINE_M)

    os.makedirs(out_dir, exist_ok=True)
    start = time.time()
    render_view(left, os.path.join(out_dir, "left.png"), rng.randrange(1 << 30))
    render_view(right, os.path.join(out_dir, "right.png"), rng.randrange(1 << 30))
    seconds = time.time() - start
    write_rig_yaml(os.path.join(out_dir, "rig.yaml"), rig)
    record = truth_record(frame, model, camera_from_pallet, rig, "blender_" + frame["side"],
                          args.seed)
    with open(os.path.join(out_dir, "truth.json"), "w") as out:
        out.write(to_json(record) + "\n")
    return seconds, denoise


def main():
    args = parse_args()
    with open(args.model) as f:
        model = json.load(f)
    sides = ["short", "long"] if args.side == "both" else [args.side]
    for side in sides:
        if side not in model.get("sides", {}):
            sys.exit("blender_crosscheck: %s has no side '%s'" % (args.model, side))
    for i in range(args.first, args.first + args.frames):
        plan_rng = random.Random("plan:%d:%d" % (args.seed, i))
        frame = plan_frame(i, sides, plan_rng)
        out_dir = os.path.join(args.out, "frame_%03d" % i)
        seconds, denoise = render_frame(frame, model, args, out_dir)
        what = ("%s side, offset x %+.1f y %+.1f z %+.1f mm, yaw %+.2f deg"
                % (frame["side"], frame["lateral_m"] * 1e3, frame["vertical_m"] * 1e3,
                   frame["depth_m"] * 1e3, frame["yaw_deg"]) if frame["present"]
                else "%s side, empty slot" % frame["side"])
        print("blender_crosscheck: %s: %s; %d samples%s, %.1f s"
              % (out_dir, what, args.samples, " + denoiser" if denoise else ", no denoiser",
                 seconds), flush=True)


if __name__ == "__main__":
    main()
