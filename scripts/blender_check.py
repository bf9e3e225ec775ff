# Imports a PanoMan .glb with Blender's own glTF importer (headless) and checks that Blender finds
# what the file carries. Run through scripts/blender-check.sh:
#
#   blender -b --factory-startup --python-exit-code 1 --python scripts/blender_check.py -- \
#       FILE KIND [--render PNG [--beside OTHER.glb]] [--bend DEG] [--twist DEG] [--as-imported]
#
# KIND is what the file is: "mesh" (a body, optionally with morph targets), "rig" (`panoman
# export-rig`: a skinned body) or "anim" (`panoman animate`: an animation). The expectations
# come from the file itself (its JSON chunk), so the check needs no other input:
#   - the body's vertex count: POSITION's count (Blender's importer, with its default options,
#     keeps the vertices glTF splits at the UV seams apart);
#   - a UV layer when the body has TEXCOORD_0;
#   - the shape keys: "Basis" and the names of mesh.extras.targetNames, in order;
#   - rig: an armature with one bone per joint of the skin; then the left elbow is bent by
#     --bend degrees (90) and the forearm twisted by --twist degrees (150) about its bone, and
#     the skinned arm must move (the wrist's vertices by more than 5 cm) while the right foot stays
#     (under 1 mm), the wrist joint must land where the skeleton puts it (within 1 mm) and the
#     vertices skinned to the left hand alone must follow its bone (within 1 cm);
#   - anim: the scene's frame range covers the animation's key times at the file's frame rate
#     (the frames that mesh.extras.fps names), and the body changes between the first and a later
#     frame as the file's weights say; when the file has the eyes (nodes eye_l and eye_r, a body
#     on the template), Blender finds both eye meshes (the file's vertex count, a UV layer, the
#     eye texture) as children of the body, each with an action keyed over the body's frame range,
#     and each eyeball keeps its place in its socket as the clip plays: its distance from the
#     centroid of the body vertices within 3 cm of it at the first frame changes by under 2 mm by
#     the middle frame.
# --as-imported leaves a rig in the pose its file holds (export-rig --pose) instead of posing it.
# --render writes a picture of the left arm as the checks left it (posed, for a rig), and with
# --beside another export's body imported as it is (e.g. PanoMan's own mesh at the same pose)
# to its right.
# Prints one JSON line ({"file", "kind", "ok", "checks": [...], "failures": [...]}) and exits 1
# when a check fails (--python-exit-code 1 turns an exception into exit code 1 too).
import json
import math
import struct
import sys

import numpy

# Debian's numpy 1.24 removed numpy.bool, which Blender 3.4's glTF importer still uses.
numpy.bool = bool

import bpy  # noqa: E402
import mathutils  # noqa: E402


def glb_json(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67:
        raise SystemExit(f"{path}: not a binary glTF file")
    chunk_length, chunk_type = struct.unpack_from("<II", data, 12)
    return json.loads(data[20:20 + chunk_length].decode("utf-8"))


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) < 2 or argv[1] not in ("mesh", "rig", "anim"):
        raise SystemExit("usage: blender_check.py -- FILE mesh|rig|anim [--render PNG] "
                         "[--bend DEG] [--twist DEG]")
    args = {"file": argv[0], "kind": argv[1], "render": None, "beside": None, "bend": 90.0,
            "twist": 150.0, "as-imported": False}
    i = 2
    while i < len(argv):
        key = argv[i].lstrip("-")
        if key == "as-imported":
            args[key] = True
            i += 1
            continue
        if key not in ("render", "beside", "bend", "twist") or i + 1 >= len(argv):
            raise SystemExit(f"blender_check.py: unknown or incomplete option {argv[i]}")
        args[key] = argv[i + 1] if key in ("render", "beside") else float(argv[i + 1])
        i += 2
    return args


class Report:
    def __init__(self, args):
        self.out = {"file": args["file"], "kind": args["kind"], "checks": [], "failures": []}

    def check(self, name, ok, detail):
        self.out["checks"].append({"name": name, "ok": bool(ok), "detail": detail})
        if not ok:
            self.out["failures"].append(f"{name}: {detail}")

    def finish(self):
        self.out["ok"] = not self.out["failures"]
        print(json.dumps(self.out))
        sys.stdout.flush()
        return 0 if self.out["ok"] else 1


def evaluated_positions(obj):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    world = obj.matrix_world
    co = numpy.array([tuple(world @ v.co) for v in mesh.vertices])
    evaluated.to_mesh_clear()
    return co


def body_object():
    for obj in bpy.data.objects:
        if obj.type == "MESH" and (obj.name == "body" or obj.data.name == "body"):
            return obj
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    return meshes[0] if len(meshes) == 1 else None


def check_body(report, gltf, body):
    mesh_index = next(i for i, m in enumerate(gltf["meshes"]) if m.get("name") == "body"
                      or len(gltf["meshes"]) == 1)
    gmesh = gltf["meshes"][mesh_index]
    prim = gmesh["primitives"][0]
    extras = gmesh.get("extras", {})
    positions = gltf["accessors"][prim["attributes"]["POSITION"]]["count"]
    template = extras.get("templateVertex")
    got = len(body.data.vertices)
    # Blender 3.4's importer (default options, as a user imports) keeps the file's vertices:
    # the copies at the UV seams stay apart, so the count is POSITION's.
    report.check("vertex count", got == positions,
                 f"Blender has {got}, the file {positions}"
                 + (f" ({len(set(template))} template vertices before its UV seams)" if template else ""))
    if "TEXCOORD_0" in prim["attributes"]:
        report.check("UV layer", len(body.data.uv_layers) >= 1,
                     f"{len(body.data.uv_layers)} UV layers")
    names = extras.get("targetNames", [])
    keys = body.data.shape_keys.key_blocks if body.data.shape_keys else []
    got_names = [k.name for k in keys][1:]
    # Blender makes names unique and limits them to 63 bytes; PanoMan's names are short.
    report.check("shape keys", got_names == names,
                 f"{len(got_names)} shape keys after Basis, the file names {len(names)}"
                 + ("" if got_names == names else f"; first differing: "
                    f"{next((a, b) for a, b in zip(got_names + [''] * len(names), names) if a != b)}"))
    return extras


def axis_rotation(axis, degrees, centre):
    r = mathutils.Matrix.Rotation(math.radians(degrees), 4, axis.normalized())
    return mathutils.Matrix.Translation(centre) @ r @ mathutils.Matrix.Translation(-centre)


def check_rig(report, gltf, body, args):
    skins = gltf.get("skins", [])
    report.check("skin in file", len(skins) == 1, f"{len(skins)} skins")
    if not skins:
        return
    skin = skins[0]
    joints = [gltf["nodes"][j]["name"] for j in skin["joints"]]
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    report.check("armature", len(arms) == 1, f"{len(arms)} armatures")
    if len(arms) != 1:
        return
    arm = arms[0]
    bones = [b.name for b in arm.data.bones]
    report.check("bone count", len(bones) == len(joints) and set(bones) == set(joints),
                 f"{len(bones)} bones, the skin has {len(joints)} joints")
    if args["as-imported"]:
        # The pose the file holds (export-rig --pose: a one-key animation), not the check's own.
        bpy.context.scene.frame_set(0)
        return
    for needed in ("shoulder_l", "elbow_l", "wrist_l", "ankle_r"):
        if needed not in bones:
            report.check("arm bones", False, f"no bone {needed}")
            return
    rest = evaluated_positions(body)
    pose = arm.pose.bones
    world = arm.matrix_world
    # Rest joint positions in world space: the bones' heads.
    head = {n: world @ arm.data.bones[n].head_local for n in ("shoulder_l", "elbow_l", "wrist_l")}
    forearm = (head["wrist_l"] - head["elbow_l"]).normalized()
    # Forward is the character's facing: glTF +z, Blender's -y after the importer's axis change.
    forward = mathutils.Vector((0.0, -1.0, 0.0))
    forward = (forward - forward.dot(forearm) * forearm).normalized()
    hinge = forearm.cross(forward)
    # Bend about the hinge (the forearm swings forward), after twisting about the forearm.
    motion = axis_rotation(hinge, args["bend"], head["elbow_l"]) @ \
        axis_rotation(forearm, args["twist"], head["elbow_l"])
    elbow = pose["elbow_l"]
    elbow.matrix = world.inverted() @ motion @ world @ elbow.matrix
    bpy.context.view_layer.update()
    posed = evaluated_positions(body)
    wrist_expected = motion @ head["wrist_l"]
    wrist_got = world @ pose["wrist_l"].head
    err = (wrist_got - wrist_expected).length
    report.check("wrist joint", err < 1e-3, f"{1000 * err:.3f} mm from the skeleton's")
    # Vertices skinned to the left hand only (wrist_l and its fingers) and the right foot.
    groups = {g.index: g.name for g in body.vertex_groups}
    hand_names = {"wrist_l"} | {n for n in bones if n.endswith("_l") and
                                any(n.startswith(f) for f in ("thumb", "index", "middle", "ring", "pinky"))}
    hand, foot = [], []
    for v in body.data.vertices:
        w = {groups[g.group]: g.weight for g in v.groups if g.weight > 0}
        total = sum(w.values())
        if total > 0 and sum(x for n, x in w.items() if n in hand_names) / total > 0.999:
            hand.append(v.index)
        if total > 0 and sum(x for n, x in w.items() if n in ("ankle_r", "toes_r")) / total > 0.999:
            foot.append(v.index)
    report.check("hand vertices", len(hand) > 20 and len(foot) > 20,
                 f"{len(hand)} vertices on the left hand alone, {len(foot)} on the right foot")
    if not hand or not foot:
        return
    moved = numpy.linalg.norm(posed[hand] - rest[hand], axis=1).min()
    report.check("skinned arm moves", moved > 0.05, f"the left hand moves {100 * moved:.1f} cm at least")
    still = numpy.linalg.norm(posed[foot] - rest[foot], axis=1).max()
    report.check("rest of the body stays", still < 1e-3, f"the right foot moves {1000 * still:.3f} mm")
    # The hand's vertices are carried by the wrist bone as it moved (its rest-to-pose matrix).
    m = world @ pose["wrist_l"].matrix @ arm.data.bones["wrist_l"].matrix_local.inverted() @ world.inverted()
    expected = numpy.array([tuple(m @ mathutils.Vector(rest[i])) for i in hand])
    follow = numpy.linalg.norm(posed[hand] - expected, axis=1).max()
    report.check("hand follows the bones", follow < 0.01, f"{1000 * follow:.2f} mm at most")


def check_anim(report, gltf, body, extras):
    anims = gltf.get("animations", [])
    report.check("animation in file", len(anims) == 1, f"{len(anims)} animations")
    if not anims:
        return
    anim = anims[0]
    times = gltf["accessors"][anim["samplers"][0]["input"]]
    t0, t1 = times["min"][0], times["max"][0]
    fps = float(extras.get("fps", bpy.context.scene.render.fps))
    scene = bpy.context.scene
    first, last = round(t0 * fps), round(t1 * fps)
    key = body.data.shape_keys
    action = key.animation_data.action if key and key.animation_data else None
    report.check("shape key action", action is not None and len(action.fcurves) > 0,
                 f"{len(action.fcurves) if action else 0} animated shape keys")
    if action is None:
        return
    # The importer keys frame = time * the scene's fps + its start: the range must be as long as
    # the file's at the scene's rate, which the check sets to the file's before importing.
    start, end = (round(x) for x in action.frame_range)
    report.check("frame range", end - start == last - first and scene.render.fps == round(fps),
                 f"Blender keys frames {start}..{end} at {scene.render.fps} fps, the file's keys "
                 f"span {first}..{last} at {fps:g} fps")
    scene.frame_set(start)
    a = evaluated_positions(body)
    eyes = eye_objects(report, gltf, body, (start, end))
    eyes_a = {name: evaluated_positions(o).mean(axis=0) for name, o in eyes.items()}
    scene.frame_set(start + (end - start) // 2)
    b = evaluated_positions(body)
    moved = numpy.linalg.norm(a - b, axis=1).max()
    report.check("animation plays", moved > 1e-3, f"the body moves {100 * moved:.2f} cm at most "
                 f"from the first frame to the middle one")
    for name, obj in eyes.items():
        near = numpy.linalg.norm(a - eyes_a[name], axis=1) < 0.03
        if not near.any():
            report.check(f"{name} in its socket", False, "no body vertex within 3 cm of the eye")
            continue
        before = numpy.linalg.norm(eyes_a[name] - a[near].mean(axis=0))
        after = numpy.linalg.norm(evaluated_positions(obj).mean(axis=0) - b[near].mean(axis=0))
        report.check(f"{name} in its socket", abs(after - before) < 2e-3,
                     f"{1000 * before:.2f} mm from the flesh around it at the first frame, "
                     f"{1000 * after:.2f} mm at the middle one; the eye moves "
                     f"{100 * numpy.linalg.norm(evaluated_positions(obj).mean(axis=0) - eyes_a[name]):.2f} cm")


def eye_objects(report, gltf, body, frame_range):
    """The eye meshes of an animation (nodes eye_l and eye_r), checked as Blender imported them:
    {name: object}, empty for a file without them."""
    nodes = {n["name"]: n for n in gltf.get("nodes", []) if n.get("name") in ("eye_l", "eye_r")
             and "mesh" in n}
    found = {}
    for name, node in sorted(nodes.items()):
        obj = bpy.data.objects.get(name)
        prim = gltf["meshes"][node["mesh"]]["primitives"][0]
        count = gltf["accessors"][prim["attributes"]["POSITION"]]["count"]
        if obj is None or obj.type != "MESH":
            report.check(f"{name} mesh", False, "no such mesh object")
            continue
        textured = any(n.type == "TEX_IMAGE" and n.image is not None
                       for m in obj.data.materials if m and m.use_nodes for n in m.node_tree.nodes)
        report.check(f"{name} mesh", len(obj.data.vertices) == count and len(obj.data.uv_layers) >= 1
                     and textured and obj.parent == body,
                     f"{len(obj.data.vertices)} vertices (the file {count}), "
                     f"{len(obj.data.uv_layers)} UV layers, {'a' if textured else 'no'} texture, "
                     f"parent {obj.parent.name if obj.parent else None}")
        action = obj.animation_data.action if obj.animation_data else None
        paths = sorted({c.data_path for c in action.fcurves}) if action else []
        span = tuple(round(x) for x in action.frame_range) if action else None
        report.check(f"{name} animation", paths == ["location", "rotation_quaternion", "scale"]
                     and span == tuple(frame_range),
                     f"keys {paths} over frames {span}, the body's {tuple(frame_range)}")
        found[name] = obj
    return found


def arm_vertices(body):
    """The vertices skinned mostly to the left arm (shoulder_l down), or for a body without a
    skin those left of x = 0.12 m above the hips."""
    groups = {g.index: g.name for g in body.vertex_groups}
    arm = {n for n in groups.values() if n.endswith("_l") and not n.startswith(
        ("clavicle", "hip", "knee", "ankle", "toes", "eye"))}
    picked = [v.index for v in body.data.vertices
              if sum(g.weight for g in v.groups if groups.get(g.group) in arm) > 0.5]
    return picked


def render(path, beside):
    """Renders the left arm of the body (as the checks posed it) seen from the character's left,
    and with `beside` another export's body (imported as it is) to its right, the same vertices
    framed: orthographic, Cycles on the CPU."""
    scene = bpy.context.scene
    body = body_object()
    picked = arm_vertices(body)
    co = evaluated_positions(body)
    if not picked:
        picked = [i for i in range(len(co)) if co[i, 0] > 0.12 and co[i, 2] > 1.0]
    arm = co[picked]
    lo, hi = arm.min(axis=0), arm.max(axis=0)
    extent = float(hi[1] - lo[1])
    if beside:
        before = set(bpy.data.objects)
        bpy.ops.import_scene.gltf(filepath=beside)
        new = [o for o in bpy.data.objects if o not in before]
        other = next((o for o in new if o.type == "MESH" and o.data.name.startswith("body")), None)
        if other is not None:
            # Its arm where this one's is, moved back (Blender's +y, right in the picture).
            other_co = evaluated_positions(other)[picked]
            shift = mathutils.Vector((arm.mean(axis=0) - other_co.mean(axis=0)).tolist())
            shift.y += extent * 1.25
            for o in new:
                if o.parent is None:
                    o.location = o.location + shift
            hi = numpy.maximum(hi, other_co.max(axis=0) + numpy.array(shift))
            lo = numpy.minimum(lo, other_co.min(axis=0) + numpy.array(shift))
    centre = mathutils.Vector(((lo + hi) / 2).tolist())
    cam_data = bpy.data.cameras.new("camera")
    cam = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    # From the character's left (+x), looking at -x: the picture's right is Blender's +y.
    cam.location = centre + mathutils.Vector((5, 0, 0))
    cam.rotation_euler = (math.radians(90), 0, math.radians(90))
    cam_data.type = "ORTHO"
    width, height = float(hi[1] - lo[1]), float(hi[2] - lo[2])
    cam_data.ortho_scale = max(width, height) * 1.25
    light = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    light.rotation_euler = (math.radians(40), 0, math.radians(120))
    light.data.energy = 3
    scene.collection.objects.link(light)
    world = bpy.data.worlds.new("world")
    world.color = (0.25, 0.25, 0.28)
    scene.world = world
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 24
    scene.cycles.use_denoising = False  # Debian builds Blender without OpenImageDenoise
    scene.cycles.device = "CPU"
    scene.render.resolution_y = 480
    scene.render.resolution_x = int(min(1600, max(320, 480 * (width + 0.15 * height) / max(1.15 * height, 1e-6))))
    cam_data.sensor_fit = "AUTO"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def main():
    args = parse_args()
    report = Report(args)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    gltf = glb_json(args["file"])
    # The animation's own rate (panoman animate writes it in the body's extras) as the scene's,
    # so that Blender plays it at that rate: the importer converts key times with the scene's fps.
    for m in gltf.get("meshes", []):
        fps = m.get("extras", {}).get("fps") if isinstance(m.get("extras"), dict) else None
        if fps:
            bpy.context.scene.render.fps = round(fps)
    bpy.ops.import_scene.gltf(filepath=args["file"])
    body = body_object()
    report.check("body mesh", body is not None, "a mesh named body" if body else "no body mesh")
    if body is None:
        return report.finish()
    extras = check_body(report, gltf, body)
    if args["kind"] == "rig":
        check_rig(report, gltf, body, args)
    if args["kind"] == "anim":
        check_anim(report, gltf, body, extras)
    if args["render"]:
        render(args["render"], args["beside"])
    return report.finish()


sys.exit(main())
