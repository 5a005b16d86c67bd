"""Runs inside Blender (`blender -b --python scripts/blender_bvh.py -- MODE ...`) for
scripts/check-blender.sh. Blender's own BVH importer and exporter, default options and axes.

  read IN.bvh OUT.json     import IN.bvh, write every bone's head per frame (file axes, file units)
  export IN.bvh OUT.bvh    import IN.bvh (identity axes, file fps), export it with bpy.ops.export_anim.bvh

Positions are read back from the armature's pose bones (`matrix_world @ pose_bone.head`) and
turned back from Blender's Z-up into the file's Y-up with the inverse of the importer's own axis
conversion, so they compare directly with the joints the file was made from.
"""
import json
import os
import sys

import bpy
from bpy_extras.io_utils import axis_conversion


def _patch_importer_open():
    """Debian 12's Blender 3.4.1 importer opens files with mode 'rU', which the Python 3.11 it
    runs on rejects (ValueError: invalid mode); strip the 'U' (text mode already reads universal
    newlines). Nothing else of Blender's importer is changed."""
    import builtins

    from io_anim_bvh import import_bvh as module

    def open_without_u(path, mode="r", *args, **kwargs):
        return builtins.open(path, mode.replace("U", ""), *args, **kwargs)

    module.open = open_without_u


def frame_count(path):
    with open(path) as f:
        for line in f:
            if line.strip().lower().startswith("frames:"):
                return int(line.split(":")[1])
    raise SystemExit(f"{path}: no 'Frames:' line")


def import_bvh(path, **options):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    _patch_importer_open()
    # Defaults unless given: axis_forward='-Z', axis_up='Y', scale 1.
    bpy.ops.import_anim.bvh(filepath=path, **options)
    arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    return arm


def main(argv):
    mode, src, out = argv[0], os.path.abspath(argv[1]), os.path.abspath(argv[2])
    frames = frame_count(src)
    if mode == "export":
        # Blender's exporter writes its own Z-up space and the scene's frame rate: import with
        # the identity axis conversion and the file's rate so the export is Y-up at 20 fps again.
        arm = import_bvh(src, axis_forward="Y", axis_up="Z", update_scene_fps=True)
    else:
        arm = import_bvh(src)
    scene = bpy.context.scene
    start = 1  # the importer's default frame_start
    if mode == "read":
        back = axis_conversion(from_forward="-Z", from_up="Y").to_4x4().inverted()
        names = [b.name for b in arm.pose.bones]
        positions = []
        for f in range(start, start + frames):
            scene.frame_set(f)
            positions.append(
                [list(back @ (arm.matrix_world @ arm.pose.bones[n].head)) for n in names]
            )
        with open(out, "w") as fh:
            json.dump({"names": names, "positions": positions}, fh)
    elif mode == "export":
        bpy.context.view_layer.objects.active = arm
        arm.select_set(True)
        bpy.ops.export_anim.bvh(filepath=out, frame_start=start, frame_end=start + frames - 1)
    else:
        raise SystemExit(f"unknown mode {mode!r}")


main(sys.argv[sys.argv.index("--") + 1:])
