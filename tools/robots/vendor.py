#!/usr/bin/env python3
"""Vendors the Franka Panda and UR5 descriptions from the PyPI package
example-robot-data 6.0.0 into robots/panda/ and robots/ur5/.

Usage (from the repository root):
    python3 -m venv /tmp/rv && /tmp/rv/bin/pip download --no-deps -d /tmp/dl example-robot-data==6.0.0
    mkdir -p /tmp/erd && (cd /tmp/erd && unzip -q -o /tmp/dl/example_robot_data-6.0.0-0-py3-none-any.whl)
    python3 tools/robots/vendor.py /tmp/erd/cmeel.prefix/share/example-robot-data/robots

Changes made to each URDF (text edits only, everything else byte-identical):
  * every <visual>...</visual> element is removed (they reference multi-MB
    COLLADA meshes that are not vendored);
  * mesh filenames "package://example-robot-data/robots/<pkg>/meshes/.../X.stl"
    are rewritten to "meshes/collision/X.stl" (relative to the URDF file).
"""
import hashlib
import os
import re
import shutil
import sys

ROBOTS = {
    "panda": {
        "urdf": "panda_description/urdf/panda.urdf",
        "out": "panda.urdf",
        "meshdir": "panda_description/meshes/collision",
        "prefix": "package://example-robot-data/robots/panda_description/meshes/collision/",
        "license": "panda_description/LICENSE",
    },
    "ur5": {
        "urdf": "ur_description/urdf/ur5_joint_limited_robot.urdf",
        "out": "ur5.urdf",
        "meshdir": "ur_description/meshes/ur5/collision",
        "prefix": "package://example-robot-data/robots/ur_description/meshes/ur5/collision/",
        # ur_description carries no licence file of its own; its README says
        # "license: BSD"; the package-wide licence file is used.
        "license": "../../../../example_robot_data-6.0.0.dist-info/licenses/LICENSE",
    },
}


def sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def main():
    src = sys.argv[1]
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
    for name, r in ROBOTS.items():
        out = os.path.join(root, "robots", name)
        os.makedirs(os.path.join(out, "meshes", "collision"), exist_ok=True)
        upath = os.path.join(src, r["urdf"])
        text = open(upath, encoding="utf-8").read()
        print(f"{name}: {r['urdf']} sha256={sha256(upath)}")
        text, nvis = re.subn(r"[ \t]*<visual>.*?</visual>[ \t]*\n", "", text, flags=re.S)
        used = sorted(set(re.findall(re.escape(r["prefix"]) + r"([^\"]+)", text)))
        text = text.replace(r["prefix"], "meshes/collision/")
        assert "package://" not in text, "unrewritten package:// path"
        with open(os.path.join(out, r["out"]), "w", encoding="utf-8") as f:
            f.write(text)
        print(f"  removed {nvis} <visual> elements; meshes: {used}")
        for m in used:
            mp = os.path.join(src, r["meshdir"], m)
            shutil.copyfile(mp, os.path.join(out, "meshes", "collision", m))
            print(f"  {r['meshdir']}/{m} sha256={sha256(mp)}")
        lp = os.path.normpath(os.path.join(src, r["license"]))
        shutil.copyfile(lp, os.path.join(out, "LICENSE"))
        print(f"  LICENSE from {lp} sha256={sha256(lp)}")


if __name__ == "__main__":
    main()
