"""No MAVLink number written as a literal in gcs/ or sitl_mock/: pymavlink's names instead
(issue 19: ``MAV_CMD_NAV_WAYPOINT``, not ``command == 16``; LOITER from pymavlink's mode mappings,
not 12 / 5; ``MAV_MISSION_TYPE_*``, not 0 / 1 / 2).

An AST walk over every module flags an int literal that is

* compared with a MAVLink enum field or message id (``msg.command == 16``, ``frame in (3, 6)``,
  ``get_msgId() == 40``, ``mission_type_of(msg) == 0``);
* assigned to one (``it.frame = 3``, ``mission_type: int = 0`` in a dataclass, a parameter's
  default ``mission_type=0``), or to a name that holds MAVLink numbers by its name
  (``LOITER_MODE = 12``, ``PX4_AUTO_LOITER = (4, 3)``, ``AP_MODES = {"AUTO": 10}``);
* passed as a keyword for one (``f(frame=6)``);
* the default of ``getattr(msg, "mission_type", 0)``;
* given to an enum field of a pymavlink message constructor (or our MissionItem) by position
  (``MAVLink_mission_ack_message(255, 190, 4, 0)``: ``type`` and ``mission_type``);
* in a dict / set / tuple beside pymavlink names (``{M.MAV_TYPE_FIXED_WING: 12}``).

The enum fields are pymavlink's own (``fieldenums_by_name`` of every message of the common and
ardupilotmega dialects) plus the names this code gives them (``custom_mode``, ``mav_type``,
``vehicle_type``, ``compid``...).  ``ALLOWED`` lists, with a reason, the few places where a
literal is not a MAVLink number.  ``PENDING`` lists sitl_mock modules still being cleaned on
branch ``mock`` (its engineer empties it); a module there that has become clean fails too, so
the list only shrinks.
"""
from __future__ import annotations

import ast
import pathlib
import re

import pytest
from pymavlink.dialects.v20 import ardupilotmega, common

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("gcs", "sitl_mock", "ap_mission")


def _message_classes():
    out = {}
    for dialect in (common, ardupilotmega):
        for name in dir(dialect):
            cls = getattr(dialect, name)
            if name.startswith("MAVLink_") and name.endswith("_message") and hasattr(cls, "fieldnames"):
                out.setdefault(name, cls)
    return out


MESSAGES = _message_classes()


def _exchanged() -> list:
    """The messages gcs and sitl_mock build or name (``MAVLink_x_message``, ``"X"``)."""
    src = "".join(p.read_text() for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))
    names = set(re.findall(r"MAVLink_(\w+?)_message", src))
    names |= {n.lower() for n in re.findall(r"[\"']([A-Z][A-Z0-9_]+)[\"']", src)}
    return [MESSAGES[f"MAVLink_{n}_message"] for n in names if f"MAVLink_{n}_message" in MESSAGES]


#: every field pymavlink types with a MAVLink enum in the messages exchanged here, and the names
#: our code gives such values
ENUM_FIELDS = ({f for cls in _exchanged() for f in getattr(cls, "fieldenums_by_name", {})}
               | {"custom_mode", "mav_type", "vehicle_type", "msgid", "msg_id", "compid", "comp",
                  "target_component", "ack_type", "autopilot", "frame", "command", "mission_type"})
BITMASKS = {f for cls in MESSAGES.values()
            for f, d in getattr(cls, "fielddisplays_by_name", {}).items() if d == "bitmask"}


class _ItemFields:
    """Our own MISSION_ITEM_INT records (gcs.mission.items.MissionItem, sitl_mock.mission.Item):
    the message's fields without the targets, in order."""

    fieldnames = [f for f in common.MAVLink_mission_item_int_message.fieldnames
                  if f not in ("target_system", "target_component")]
    fieldenums_by_name = common.MAVLink_mission_item_int_message.fieldenums_by_name


_ITEMS = {"MissionItem": _ItemFields, "Item": _ItemFields}
#: calls whose result is a MAVLink number (compared with a literal: flagged)
ENUM_CALLS = {"get_msgId", "get_srcComponent"}
#: names that by their words hold MAVLink numbers (modes, commands, frames, mission types ...)
NAME_WORDS = re.compile(r"(?i)(^|_)(modes?|loiter|cmds?|commands?|frames?|mission_types?|autopilots?|"
                        r"msgids?|msg_ids?|compids?|comp_ids?|mav_types?|severity|fence|rally|mission)(_|$)")

#: (path, line text fragment): literals that are not MAVLink numbers, each with its reason
ALLOWED: dict[tuple[str, str], str] = {
    ("gcs/mission/waypoints.py", "MAV.MAV_FRAME_GLOBAL_"): "QGroundControl's AltMode numbers (1 relative, "
    "2 absolute, 4 terrain) of a .plan file, not MAVLink's",
    ("sitl_mock/_mav.py", "_OPAQUE_OFFSET = {"): "byte offsets of opaque_id in the payloads",
}

#: sitl_mock modules still holding literals, cleaned on branch ``mock`` (this list only shrinks)
PENDING: set[str] = set()


def _int(node) -> bool:
    return isinstance(node, ast.Constant) and type(node.value) is int


def _ints(node) -> list:
    """The int literals of ``node`` (itself, or the elements of a tuple / list / set literal)."""
    if _int(node):
        return [node]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) and _int(node.operand):
        return [node]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [e for e in node.elts if _int(e)]
    return []


def _mav_name(node) -> bool:
    """A pymavlink name: ``X.MAV_...`` / ``X.MAVLINK_MSG_ID_...`` or another enum entry of it."""
    attr = node.attr if isinstance(node, ast.Attribute) else node.id if isinstance(node, ast.Name) else ""
    return bool(attr) and (attr.startswith(("MAV_", "MAVLINK_MSG_ID_")) or attr in _ENUM_ENTRIES)


_ENUM_ENTRIES = {e.name for en in common.enums.values() for e in en.values()}


def _field_name(node) -> str | None:
    """The enum field an expression reads: ``x.frame``, ``frame``, ``int(x.frame)``,
    ``mission_type_of(msg)``, ``msg.get_msgId()``."""
    if isinstance(node, ast.Call):
        f = node.func
        fname = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
        if fname in ("int", "float") and node.args:
            return _field_name(node.args[0])
        if fname in ENUM_CALLS:
            return fname
        base = fname.removesuffix("_of")
        return base if base != fname and base in ENUM_FIELDS else None
    if isinstance(node, ast.Attribute):
        return node.attr if node.attr in ENUM_FIELDS else None
    if isinstance(node, ast.Name):
        return node.id if node.id in ENUM_FIELDS else None
    return None


def _target_names(node) -> list[str]:
    if isinstance(node, (ast.Tuple, ast.List)):
        return [n for e in node.elts for n in _target_names(e)]
    if isinstance(node, ast.Attribute):
        return [node.attr]
    if isinstance(node, ast.Name):
        return [node.id]
    return []


def _holds_numbers(name: str) -> bool:
    return name in ENUM_FIELDS or bool(NAME_WORDS.search(name))


def _container_ints(node) -> list:
    """Int literals inside a dict / set / tuple / list literal (values, keys, elements)."""
    if isinstance(node, ast.Dict):
        out = []
        for k, v in zip(node.keys, node.values):
            out += _ints(k) if k is not None else []
            out += _ints(v) + _container_ints(v)
        return out
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return _ints(node) + [i for e in node.elts for i in _container_ints(e)]
    return []


class _Finder(ast.NodeVisitor):
    def __init__(self):
        self.hits: list[tuple[int, str]] = []

    def _hit(self, node, why: str) -> None:
        self.hits.append((node.lineno, why))

    def visit_Compare(self, node):
        sides = [node.left, *node.comparators]
        fields = [f for f in map(_field_name, sides) if f]
        if fields:
            for side in sides:
                for lit in _ints(side):
                    self._hit(lit, f"{lit.value if _int(lit) else '-'} compared with {fields[0]}")
        self.generic_visit(node)

    def _assigned(self, targets, value) -> None:
        if value is None:
            return
        for name in (n for t in targets for n in _target_names(t)):
            if not _holds_numbers(name):
                continue
            lits = _ints(value) + _container_ints(value) if not _int(value) else [value]
            if isinstance(value, ast.Tuple) and len(targets) == 1 and isinstance(targets[0], ast.Tuple):
                lits = _ints(value)
            for lit in lits:
                self._hit(lit, f"literal assigned to {name}")
            return

    def visit_Assign(self, node):
        self._assigned(node.targets, node.value)
        self.generic_visit(node)

    def visit_AnnAssign(self, node):
        self._assigned([node.target], node.value)
        self.generic_visit(node)

    def _defaults(self, args) -> None:
        pos = args.posonlyargs + args.args
        for a, d in zip(pos[len(pos) - len(args.defaults):], args.defaults):
            if a.arg in ENUM_FIELDS and _int(d):
                self._hit(d, f"default of parameter {a.arg}")
        for a, d in zip(args.kwonlyargs, args.kw_defaults):
            if d is not None and a.arg in ENUM_FIELDS and _int(d):
                self._hit(d, f"default of parameter {a.arg}")

    def visit_FunctionDef(self, node):
        self._defaults(node.args)
        self.generic_visit(node)

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_Lambda(self, node):
        self._defaults(node.args)
        self.generic_visit(node)

    def visit_Call(self, node):
        for kw in node.keywords:
            if kw.arg in ENUM_FIELDS:
                for lit in _ints(kw.value):
                    self._hit(lit, f"keyword {kw.arg}")
        f = node.func
        cname = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
        if cname == "getattr" and len(node.args) == 3 and isinstance(node.args[1], ast.Constant) \
                and node.args[1].value in ENUM_FIELDS and _int(node.args[2]):
            self._hit(node.args[2], f"getattr default of {node.args[1].value}")
        cls = MESSAGES.get(cname) or _ITEMS.get(cname)
        if cls is not None:
            enums = getattr(cls, "fieldenums_by_name", {})
            for field, arg in zip(cls.fieldnames, node.args):
                if field in enums and _int(arg) and not (field in BITMASKS and arg.value == 0):
                    self._hit(arg, f"{cname} field {field}")
        self.generic_visit(node)

    def _beside_names(self, elements) -> None:
        if any(_mav_name(e) for e in elements if e is not None):
            for e in elements:
                for lit in _ints(e) if e is not None else []:
                    self._hit(lit, "literal beside pymavlink names")

    def visit_Dict(self, node):
        self._beside_names(node.keys)
        if any(_mav_name(k) for k in node.keys if k is not None):
            for v in node.values:
                for lit in _ints(v):
                    self._hit(lit, "value of a pymavlink-named key")
        self.generic_visit(node)

    def visit_Set(self, node):
        self._beside_names(node.elts)
        self.generic_visit(node)

    visit_Tuple = visit_Set
    visit_List = visit_Set


def literals(path: pathlib.Path) -> list[str]:
    """``path:line: why`` for every MAVLink literal of one module (the allowed ones left out)."""
    rel = path.relative_to(ROOT).as_posix()
    text = path.read_text()
    lines = text.splitlines()
    finder = _Finder()
    finder.visit(ast.parse(text, rel))
    out = []
    for line, why in sorted(set(finder.hits)):
        src = lines[line - 1]
        if any(p == rel and frag in src for (p, frag) in ALLOWED):
            continue
        out.append(f"{rel}:{line}: {why}: {src.strip()}")
    return out


def _modules():
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_mavlink_number_as_a_literal(path):
    rel = path.relative_to(ROOT).as_posix()
    found = literals(path)
    if rel in PENDING:
        assert found, f"{rel} is clean now: take it off PENDING in {__file__}"
        pytest.xfail(f"pending on branch mock: {len(found)} literal(s)")
    assert not found, "MAVLink numbers as literals (use pymavlink's names):\n" + "\n".join(found)


def test_pending_lists_only_modules_that_exist():
    assert sorted(m for m in PENDING if not (ROOT / m).is_file()) == []


def test_the_checker_finds_each_kind():
    """The rules of the module docstring, each on a line of today's kind (the test must fail
    on code like the code it was written against)."""
    src = "\n".join([
        "a = it.command == 16",
        "b = int(msg.frame) in (3, 6)",
        "c = msg.get_msgId() == 40",
        "d = mission_type_of(msg) == 0",
        "LOITER_MODE = {M.MAV_TYPE_FIXED_WING: 12}",
        "COPTER_LOITER = 5",
        "PX4_AUTO_LOITER = (4, 3)",
        "def f(x, mission_type: int = 0): pass",
        "g(frame=6)",
        "m.MAVLink_mission_ack_message(255, 190, 4, 0)",
        "h = {M.MAV_FRAME_GLOBAL, 3}",
        "class C:\n    mission_type: int = 0",
        "i = MissionItem(0, 0, 16, 1, 1, 0.0, 0.0, 0.0, 0.0, 1, 2, 3.0)",
        "j = getattr(msg, 'mission_type', 0)",
        "ok = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3)",
    ])
    finder = _Finder()
    finder.visit(ast.parse(src))
    lines = sorted({line for line, _ in finder.hits})
    assert lines == list(range(1, 12)) + [13, 14, 15], finder.hits  # not 16: names and non-enum fields
