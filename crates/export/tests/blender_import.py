"""Import a .glb with Blender as a Python module (PyPI `bpy`) and print what Blender made of it.

Usage: python blender_import.py FILE.glb|FILE.bvh FPS [FRAME...]
glTF keys are in seconds and carry no frame rate: the scene rate is set to FPS before the import,
so that Blender keys frame f of the take at scene frame f (a BVH file is imported with Blender's
BVH importer, which keys from scene frame 1; FRAME and frame_range are take frames either way).
Prints one JSON line: {"armatures": N, "bones": N, "bone_names": [...], "actions": N,
"frame_range": [first, last], "meshes": [names], "fps": F, "heads": {FRAME: {bone: [x, y, z]}}}
where heads are the evaluated bone head (joint) positions at each FRAME, in glTF axes (Blender's
importer turns glTF's y-up into Blender's z-up: glTF (x, y, z) = Blender (x, z, -y)). Exit status 2 when bpy is not
installed.
"""
import json
import sys

try:
    import bpy
except ImportError as e:  # the Rust test skips on this
    print(f"bpy is not installed: {e}", file=sys.stderr)
    sys.exit(2)

path = sys.argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.context.scene.render.fps = int(round(float(sys.argv[2])))
bpy.context.scene.render.fps_base = 1.0
if path.lower().endswith(".bvh"):
    # Blender's BVH importer: same axis change (y-up → z-up), keys from scene frame 1.
    bpy.ops.import_anim.bvh(filepath=path, frame_start=1, update_scene_fps=True)
    first_frame = 1
else:
    bpy.ops.import_scene.gltf(filepath=path)
    first_frame = 0

armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
bones = [b.name for a in armatures for b in a.data.bones]
actions = list(bpy.data.actions)
frame_range = [0, 0]
if actions:
    lo, hi = actions[0].frame_range
    frame_range = [lo - first_frame, hi - first_frame]
heads = {}
for frame in sys.argv[3:]:
    bpy.context.scene.frame_set(int(frame) + first_frame)
    pos = {}
    for a in armatures:
        for pb in a.pose.bones:
            h = a.matrix_world @ pb.head
            pos[pb.name] = [h.x, h.z, -h.y]
    heads[frame] = pos
print(
    json.dumps(
        {
            "armatures": len(armatures),
            "bones": len(bones),
            "bone_names": bones,
            "actions": len(actions),
            "frame_range": frame_range,
            "meshes": [o.name for o in bpy.data.objects if o.type == "MESH"],
            "fps": bpy.context.scene.render.fps / bpy.context.scene.render.fps_base,
            "heads": heads,
        }
    )
)
