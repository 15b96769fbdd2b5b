#!/usr/bin/env python3
"""Forward kinematics of a URDF chain (numpy + xml.etree only).

Supports revolute, continuous, prismatic and fixed joints with origin xyz/rpy
and axis. The joint vector holds the non-fixed joints of the base->tool chain,
in base->tool order.

    python3 tools/robots/fk.py robots/panda/panda.urdf --tool panda_hand \
        --point 0 0 0.1034 -- 0 -0.3 0 -2.2 0 2.0 0.785
    python3 tools/robots/fk.py robots/ur5/ur5.urdf --tool tool0 --info

With --info it prints the chain's joints with their limits and checks every
chain link's <inertial> (mass > 0, positive-definite inertia, triangle
inequality).
"""
import argparse
import math
import sys
import xml.etree.ElementTree as ET

import numpy as np


def _vec(s, default):
    if s is None:
        return np.array(default, dtype=float)
    return np.array([float(v) for v in s.split()], dtype=float)


def rpy_matrix(r, p, y):
    """URDF convention: R = Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle(axis, q):
    """Rodrigues rotation about the unit vector axis by angle q."""
    x, y, z = axis
    c, s = math.cos(q), math.sin(q)
    C = 1.0 - c
    return np.array([
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ])


def transform(R, p):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


class Joint:
    def __init__(self, el):
        self.name = el.get("name")
        self.type = el.get("type")
        self.parent = el.find("parent").get("link")
        self.child = el.find("child").get("link")
        o = el.find("origin")
        xyz = _vec(o.get("xyz") if o is not None else None, [0, 0, 0])
        rpy = _vec(o.get("rpy") if o is not None else None, [0, 0, 0])
        self.origin = transform(rpy_matrix(*rpy), xyz)
        a = el.find("axis")
        axis = _vec(a.get("xyz") if a is not None else None, [1, 0, 0])
        n = np.linalg.norm(axis)
        self.axis = axis / n if n > 0 else axis
        lim = el.find("limit")
        self.limit = None
        if lim is not None:
            self.limit = {k: float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity")
                          if lim.get(k) is not None}
        self.mimic = el.find("mimic") is not None

    def local(self, q):
        if self.type in ("revolute", "continuous"):
            return self.origin @ transform(axis_angle(self.axis, q), np.zeros(3))
        if self.type == "prismatic":
            return self.origin @ transform(np.eye(3), self.axis * q)
        if self.type == "fixed":
            return self.origin
        raise ValueError(f"joint {self.name}: unsupported type {self.type}")


class Robot:
    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.links = {l.get("name"): l for l in root.findall("link")}
        self.joints = [Joint(j) for j in root.findall("joint")]
        self.by_child = {j.child: j for j in self.joints}
        children = set(self.by_child)
        roots = [l for l in self.links if l not in children]
        if len(roots) != 1:
            raise ValueError(f"expected one root link, found {roots}")
        self.root = roots[0]

    def chain(self, tool, base=None):
        """Joints from base to tool (all types), base->tool order."""
        base = base or self.root
        out = []
        link = tool
        while link != base:
            if link not in self.by_child:
                raise ValueError(f"{base} is not an ancestor of {tool}")
            j = self.by_child[link]
            out.append(j)
            link = j.parent
        return out[::-1]

    def active(self, tool, base=None):
        return [j for j in self.chain(tool, base) if j.type != "fixed"]

    def fk(self, q, tool, base=None):
        """4x4 pose of the tool link frame in the base link frame."""
        T = np.eye(4)
        i = 0
        for j in self.chain(tool, base):
            if j.type == "fixed":
                T = T @ j.origin
            else:
                T = T @ j.local(q[i])
                i += 1
        if i != len(q):
            raise ValueError(f"chain has {i} moving joints, got {len(q)} values")
        return T

    def point(self, q, tool, tool_point=(0, 0, 0), base=None):
        T = self.fk(q, tool, base)
        return T[:3, :3] @ np.asarray(tool_point, dtype=float) + T[:3, 3]

    def check_inertials(self, tool, base=None):
        """Returns a list of (link, message) for chain links whose inertial is
        absent, massless or not physical."""
        base = base or self.root
        links = [base] + [j.child for j in self.chain(tool, base)]
        problems = []
        for name in links:
            el = self.links[name].find("inertial")
            if el is None:
                problems.append((name, "no <inertial>"))
                continue
            m = float(el.find("mass").get("value"))
            i = el.find("inertia")
            g = lambda k: float(i.get(k, "0"))
            I = np.array([[g("ixx"), g("ixy"), g("ixz")],
                          [g("ixy"), g("iyy"), g("iyz")],
                          [g("ixz"), g("iyz"), g("izz")]])
            ev = np.linalg.eigvalsh(I)
            if m <= 0:
                problems.append((name, f"mass {m}"))
            elif ev.min() <= 0:
                problems.append((name, f"inertia not positive-definite, eigenvalues {ev}"))
            elif ev[0] + ev[1] < ev[2] * (1 - 1e-9):
                problems.append((name, f"principal moments {ev} violate the triangle inequality"))
        return problems


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("urdf")
    ap.add_argument("--tool", required=True, help="tool link")
    ap.add_argument("--base", help="base link (default: URDF root)")
    ap.add_argument("--point", nargs=3, type=float, default=[0, 0, 0], help="point in the tool frame")
    ap.add_argument("--info", action="store_true", help="print chain joints, limits and inertial checks")
    ap.add_argument("q", nargs="*", type=float, help="joint values, base->tool order")
    a = ap.parse_intermixed_args(argv)
    r = Robot(a.urdf)
    if a.info:
        print(f"root: {r.root}  base: {a.base or r.root}  tool: {a.tool}")
        for j in r.chain(a.tool, a.base):
            print(f"  {j.name:32s} {j.type:10s} {j.parent} -> {j.child}  limit={j.limit}")
        probs = r.check_inertials(a.tool, a.base)
        for name, msg in probs:
            print(f"  inertial: {name}: {msg}")
        if not probs:
            print("  inertial: all chain links have mass > 0 and a physical inertia")
        if not a.q:
            return
    n = len(r.active(a.tool, a.base))
    q = a.q if a.q else [0.0] * n
    p = r.point(q, a.tool, a.point, a.base)
    print(" ".join(repr(float(v)) for v in p))


if __name__ == "__main__":
    sys.exit(main())
