"""The URDF fuzz's cases, generated from a real robot's file: every numeric attribute of every element through the
same extreme values, every link and joint duplicated and removed, loops added (used by tests/test_fuzz.py).

A case is (class, label, the mutated file's bytes); a class is what was changed and how (``inertia.ixx=nan``, ``duplicate
link``, ``loop``), so the counts say how much of the file the fuzz reached.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

# the extreme values every numeric attribute is fed
EXTREMES = ["0", "-1", "1e-300", "1e300", "1e309", "nan", "-inf", "abc"]

# (element path below a link or a joint, attribute, numbers in it)
LINK_ATTRS = [("inertial/mass", "value", 1), ("inertial/origin", "xyz", 3), ("inertial/origin", "rpy", 3)] + [
    ("inertial/inertia", k, 1) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")]
JOINT_ATTRS = [("origin", "xyz", 3), ("origin", "rpy", 3), ("axis", "xyz", 3), ("limit", "effort", 1), ("limit", "velocity", 1),
               ("limit", "lower", 1), ("limit", "upper", 1), ("dynamics", "damping", 1), ("dynamics", "friction", 1)]


def _copy(root):
    return ET.fromstring(ET.tostring(root))


def _texts(value: str, count: int) -> list[tuple[str, str]]:
    """(how, text): the value alone; for a triple, in the middle of plausible numbers (one value per class is
    enough: every entry of a triple is read by the same code)."""
    return [("", value)] if count == 1 else [("[1]", f"0.1 {value} 0.1")]


def numeric_cases(root):
    """Every numeric attribute of every link and joint that has it, through every extreme value: yields
    (class, label, bytes of the mutated file). The file is serialised once with a marker in each attribute, so a case
    is the pieces between the markers joined with the original values and the one mutated."""
    targets = []
    for kind, attrs in (("link", LINK_ATTRS), ("joint", JOINT_ATTRS)):
        for el in root.findall(kind):
            for path, attr, count in attrs:
                target = el.find(path)
                if target is not None and target.get(attr) is not None:
                    targets.append((kind, el.get("name"), path, attr, count, target))
    tree = _copy(root)
    originals = []
    for k, (kind, name, path, attr, _count, _el) in enumerate(targets):
        el = next(e for e in tree.findall(kind) if e.get("name") == name).find(path)
        originals.append(el.get(attr))
        el.set(attr, f"@@{k}@@")
    pieces = ET.tostring(tree).decode().split("@@")  # text, "0", text, "1", ...: the markers at the odd places
    for k, (kind, name, path, attr, count, _el) in enumerate(targets):
        for value in EXTREMES:
            for how, text in _texts(value, count):
                values = originals[:k] + [text] + originals[k + 1:]
                out = [p if i % 2 == 0 else values[int(p)] for i, p in enumerate(pieces)]
                yield f"{kind} {path}.{attr}{how}={value}", f"{kind} {name!r} {path} {attr}={text!r}", "".join(out).encode()


def structural_cases(root):
    """Each link and joint duplicated and removed; each joint's parent and child swapped, and its child made its
    parent; a joint from each link back to the root link and to the link before it (loops); orphan links."""
    links = [el.get("name") for el in root.findall("link")]
    for kind in ("link", "joint"):
        for i, el in enumerate(root.findall(kind)):
            r = _copy(root)
            r.append(_copy(r.findall(kind)[i]))
            yield f"duplicate {kind}", f"{kind} {el.get('name')!r} twice", ET.tostring(r)
            r = _copy(root)
            r.remove(r.findall(kind)[i])
            yield f"remove {kind}", f"without {kind} {el.get('name')!r}", ET.tostring(r)
    for i, el in enumerate(root.findall("joint")):
        r = _copy(root)
        j = r.findall("joint")[i]
        p, c = j.find("parent"), j.find("child")
        a, b = p.get("link"), c.get("link")
        p.set("link", b)
        c.set("link", a)
        yield "swap parent and child", f"joint {el.get('name')!r} reversed", ET.tostring(r)
        r = _copy(root)
        r.findall("joint")[i].find("parent").set("link", b)
        yield "joint to itself", f"joint {el.get('name')!r} from {b!r} to itself", ET.tostring(r)
    for k, link in enumerate(links[1:], start=1):
        for target in {links[0], links[k - 1]}:
            r = _copy(root)
            r.append(ET.fromstring(f'<joint name="loop" type="revolute"><parent link="{link}"/><child link="{target}"/>'
                                   '<axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-1" upper="1"/></joint>'))
            yield "loop", f"a joint from {link!r} back to {target!r}", ET.tostring(r)
    for count in (1, 50, 20_000):
        r = _copy(root)
        for k in range(count):
            r.append(ET.fromstring(f'<link name="orphan{k}"/>'))
        yield "orphan links", f"{count} orphan link(s)", ET.tostring(r)
    r = _copy(root)
    for el in r.findall("link"):
        el.set("name", "same")
    yield "every link one name", "every link named 'same'", ET.tostring(r)


def cases(root):
    yield from numeric_cases(root)
    yield from structural_cases(root)
