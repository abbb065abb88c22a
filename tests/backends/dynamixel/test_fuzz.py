"""Fuzz the DYNAMIXEL side of robokin against the XM430 emulator of ``tests/support``: the real
``dynamixel-sdk`` over a pseudo-terminal, no hardware.

* ``Backend.execute`` / ``Backend.gripper`` and the backend's own options (Python API);
* ``robokin scan`` (in-process ``main``): random and adversarial ``--port``, ``--baud`` and other
  words, options twice or missing, against missing ports, a file, a directory, ``/dev/null``,
  unusable names and the emulator; every case is one ``robokin...: error:`` line with a documented
  exit code (after the "scanning P at B baud..." progress lines) or a correct list of servos, and a
  scan never writes to a servo;
* ``robokin move/joints/home/gripper --backend dynamixel`` (in-process ``main``): commands that would
  leave the arm where it stands, mutated with bad values and options. A refused command writes no
  goal position and switches no torque on; an accepted one leaves the arm holding where robokin says.

Every input is counted for docs/reliability.md (``_reliability.fuzzed``).
"""

from __future__ import annotations

import importlib
import json
import math
import os
import re
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robokin
from robokin.backends.dynamixel import DynamixelBackend
from robokin.locking import LockedError, ResourceLock, serial_lock
from tests import _reliability
from tests.cli.test_fuzz import invoke, problems
from tests.support.dxl_emulator import DxlEmulator
from tests.support.dxl_testing import (
    TICKS_PER_RAD,
    assert_every_goal_within_limits,
    goals_outside_limits,
    wait_still,
    writes_after,
)
from tests.test_fuzz_api import OMX, SETTINGS, anything, junk, number, trajectories

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def dxl() -> Iterator[tuple[DynamixelBackend, DxlEmulator]]:
    with DxlEmulator() as emu:
        b = DynamixelBackend(OMX, port=emu.port, retries=4)
        with b:
            yield b, emu
        assert_every_goal_within_limits(emu)


def _goals(emu: DxlEmulator) -> int:
    return sum(len(emu.goal_writes(i)) for i in emu.servos)


def _call(entry: str, dxl: tuple[DynamixelBackend, DxlEmulator], f: Any) -> None:
    backend, emu = dxl
    before = _goals(emu)
    try:
        f(backend)
    except robokin.RobokinError as e:
        moved = _goals(emu) != before
        _reliability.fuzzed(entry, unexpected_motions=int(moved))
        assert "\n" not in str(e) and not moved, (str(e), moved)
        return
    except Exception as e:
        _reliability.fuzzed(entry, tracebacks=1)
        raise AssertionError(f"{entry}: {type(e).__name__}: {e}") from e
    _reliability.fuzzed(entry)


@settings(SETTINGS, max_examples=120)
@given(traj=trajectories())
def test_fuzz_dynamixel_execute_refuses_bad_trajectories_without_writing_a_goal(
    dxl: tuple[DynamixelBackend, DxlEmulator], traj: Any
) -> None:
    q = dxl[0].read_joints()  # the emulated arm stands at 0: every generated trajectory is refused
    _call("Backend.execute (dynamixel)", dxl, lambda b: b.execute(traj, cancel=threading.Event()))
    np.testing.assert_allclose(dxl[0].read_joints(), q, atol=0.01)


@settings(SETTINGS, max_examples=60)
@given(x=st.one_of(st.sampled_from([-1.0, 1.0, 0.5, -0.011]), number, junk, anything))
def test_fuzz_dynamixel_gripper_refuses_bad_widths_without_writing_a_goal(
    dxl: tuple[DynamixelBackend, DxlEmulator], x: Any
) -> None:
    g = OMX.gripper
    assert g is not None
    try:
        inside = g.lower <= float(x) <= g.upper
    except (TypeError, ValueError, OverflowError):
        inside = False
    if inside:
        return  # a valid width moves the gripper: not this test's business
    _call("Backend.gripper (dynamixel)", dxl, lambda b: b.gripper(x))


class _LockedDynamixel(DynamixelBackend):
    """What the DYNAMIXEL backend needs to take the port's lock (one method; see robokin.locking)."""

    def _resource_lock(self) -> ResourceLock:
        return serial_lock(self.port, self.lock_dir)

    lock_dir: Path | None = None


def test_a_serial_port_lock_keeps_a_second_dynamixel_backend_off_the_bus(tmp_path: Path) -> None:
    with DxlEmulator() as emu:
        _LockedDynamixel.lock_dir = tmp_path
        first = _LockedDynamixel(OMX, port=emu.port, retries=4)
        with first:
            before = _goals(emu)
            second = _LockedDynamixel(OMX, port=emu.port, retries=4)
            with pytest.raises(LockedError, match=r"the serial port .* is in use by this process"):
                second.connect()
            _reliability.fault("dynamixel", "second backend on the same serial port (lock hook)",
                               unexpected_motions=int(_goals(emu) != before))  # fmt: skip
            assert _goals(emu) == before
        with _LockedDynamixel(OMX, port=emu.port, retries=4):  # released by close
            pass


# ---------------------------------------------------------------------- the DYNAMIXEL commands, in-process
#: the rates the emulator of the scan fuzz answers at: 1 Mbps (11, 12, 15) and 4 Mbps (13); ID 14 is silent
SCAN_IDS = {1_000_000: (11, 12, 15), 4_000_000: (13,)}
PROGRESS = re.compile(r"scanning .+ at \d+ baud\.\.\.\n")


@pytest.fixture(scope="module")
def cli_env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A state directory of its own (the serial-port locks live there), no USB serial device found."""
    d = tmp_path_factory.mktemp("dxl-cli")
    scan_module = importlib.import_module("robokin.backends.dynamixel.scan")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOKIN_STATE_DIR", str(d))
        mp.delenv("ROBOKIN_DEBUG", raising=False)
        mp.setenv("COLUMNS", "120")
        mp.setattr(scan_module, "PORT_PATTERNS", (str(d / "no-such-ttyUSB*"),))  # never a real adapter
        (d / "plain-file").write_text("not a tty\n")
        (d / "a-directory").mkdir()
        yield d


def _bad_ports(d: Path) -> list[str]:
    return ["/dev/ttyUSB-robokin-missing", str(d / "plain-file"), str(d / "a-directory"), "/dev/null", "", " ",
            "\x00", "/dev/tty\x00USB0", "a\nb", "é", "x" * 5000, "relative/missing", "-", "--", "nan"]  # fmt: skip


def _scan_problems(code: int, out: str, err: str) -> list[str]:
    """``problems`` of test_fuzz_cli once the progress lines ("scanning P at B baud...") are set aside."""
    return problems(code, out, PROGRESS.sub("", err))


@pytest.fixture(scope="module")
def scan_bus(cli_env: Path) -> Iterator[DxlEmulator]:
    with DxlEmulator() as emu:
        emu[13].set("baud_rate", 6)  # 4 Mbps
        emu[14].faults.silent = True
        link = cli_env / "ttyUSB\nlink"  # a device name with a line break, linked to the emulator
        link.symlink_to(emu.port)
        yield emu
        assert not emu.writes, emu.writes[:3]  # a scan only pings


def _expected_servos(rates: list[int]) -> list[dict[str, Any]]:
    parts = {11: "joint1", 12: "joint2", 13: "joint3", 14: "joint4", 15: "gripper"}
    return [{"id": i, "model_number": 1020, "model": "XM430-W350", "baudrate": b, "firmware": 48, "part": parts[i]}
            for b in rates for i in SCAN_IDS.get(b, ())]  # fmt: skip


def _check_scan(argv: list[str], emu: DxlEmulator | None) -> tuple[int, str, str]:
    writes = len(emu.writes) if emu is not None else 0
    code, out, err = invoke(argv)
    bad = _scan_problems(code, out, err)
    wrote = emu is not None and len(emu.writes) != writes
    _reliability.fuzzed("scan", tracebacks=int(bool(bad)), unexpected_motions=int(wrote))
    assert not bad, (argv, code, bad)
    assert not wrote, (argv, "scan wrote to a servo")
    if code == 0 and "usage: robokin scan" not in out:
        assert emu is not None, (argv, out)  # nothing else answers
        scanned = [int(b) for b in re.findall(r"at (\d+) baud\.\.\.", err)]
        if "--json" in argv:
            data = json.loads(out)
            assert data["servos"] == _expected_servos(data["baudrates"]), (argv, data)
            assert not data["servos"] or os.path.realpath(data["port"]) == os.path.realpath(emu.port)
            seen = {s["id"] for s in data["servos"]}
            for i in set(range(11, 16)) - seen:
                assert any(f"ID {i} (" in n or f", {i} (" in n for n in data["notes"]), (argv, data["notes"])
        else:
            rows = [line for line in out.splitlines() if "XM430-W350 (1020)" in line]
            expected = _expected_servos(scanned)
            assert len(rows) == len(expected), (argv, out)
            for row, s in zip(rows, expected, strict=True):
                assert str(s["id"]) in row and str(s["baudrate"]) in row and s["part"] in row, (row, s)
            assert "\n" not in "".join(re.findall(r"scanning (.+?) at", err))
    elif code == 6 and "no servo answered" in err:
        assert emu is not None and not _expected_servos([int(b) for b in re.findall(r"at (\d+) baud\.\.\.", err)])
    return code, out, err


scan_words = st.one_of(
    st.sampled_from(
        [
            "57600",
            "1000000",
            "4000000",
            "9600",
            "115200",
            "12345",
            "0",
            "-1",
            "-57600",
            "57600.5",
            "1e6",
            "1_000_000",
            " 57600",
            "nan",
            "inf",
            "-inf",
            "1e308",
            "1e309",
            "9" * 400,
            "x",
            "",
            "٥٧٦٠٠",
            "0x1c200",
            "True",
            "--json",
            "--port",
            "--baud",
            "-h",
            "--bogus",
            "-x",
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    st.text(max_size=6),
)


@settings(SETTINGS, max_examples=150)
@given(data=st.data())
def test_fuzz_scan_against_missing_and_wrong_ports_is_one_line_and_a_documented_code(
    cli_env: Path, data: st.DataObject
) -> None:
    """Random --port, --baud and other words, twice or not at all, against everything but a servo bus."""
    ports = _bad_ports(cli_env)
    parts: list[list[str]] = data.draw(
        st.lists(
            st.one_of(
                st.sampled_from(ports).map(lambda p: ["--port", p]),
                st.sampled_from(ports).map(lambda p: [f"--port={p}"]),
                st.lists(scan_words, min_size=0, max_size=4).map(lambda b: ["--baud", *b]),
                st.sampled_from([["--json"], ["--json", "--json"], ["--help"], ["--bogus"], ["--port"]]),
                st.lists(scan_words, max_size=2),
            ),
            max_size=5,
        )
    )
    glob = data.draw(
        st.sampled_from([[], [], [], ["--robot", "ur5e"], ["--robot", "nosuch"], ["--base", "nan", "0", "0"]])
    )
    _check_scan([*glob, "scan", *(w for part in parts for w in part)], None)


@settings(SETTINGS, max_examples=16)
@given(data=st.data())
def test_fuzz_scan_against_the_emulator_answers_right_and_never_writes(
    cli_env: Path, scan_bus: DxlEmulator, data: st.DataObject
) -> None:
    """The emulator's bus with random --baud lists (a valid rate costs a 0.8 s broadcast ping, so
    they are few and fast ones), --json, repeated options and a later, wrong --port."""
    fast = ["1000000", "4000000", "2000000", "1e6", "4_000_000", " 1000000"]
    bad = ["57600.5", "nan", "-1", "0", "x", "", "12345", "1e300", "inf", "9" * 50, "٥", "--json"]
    rates = data.draw(st.lists(st.one_of(st.sampled_from(fast), st.sampled_from(bad)), min_size=1, max_size=3))
    if sum(r in fast for r in rates) > 2:
        rates = rates[:2]  # at most two broadcast pings per case
    extra: list[list[str]] = data.draw(
        st.lists(
            st.sampled_from(
                [
                    ["--json"],
                    ["--json"],
                    ["--port", str(cli_env / "ttyUSB\nlink")],
                    ["--port", "/dev/null"],
                    ["--port", ""],
                    ["--bogus"],
                    ["--baud", "x"],
                ]
            ),
            max_size=2,
        )
    )
    _check_scan(["scan", "--port", scan_bus.port, "--baud", *rates, *(w for e in extra for w in e)], scan_bus)


# ---------------------------------------------------------------------- motion commands on the emulator
#: the emulated arm stands at 0 rad (ticks 2048), the gripper at 0 m: these words leave it there
NEUTRAL = ["0", "-0", "0.0", "+0", " 0", "0e5", "1e-320"]
#: values a motion command must refuse (or that leave the arm where it is)
BAD = ["nan", "-nan", "inf", "-inf", "1e309", "1e308", "-1e308", "7", "-7", "720", "x", "", " ", "é", "1,5",
       "0x10", "--", "True", "None", "9" * 400]  # fmt: skip
BAD_OPTIONS = [["--duration", "0"], ["--duration", "-1"], ["--duration", "nan"], ["--duration", "x"],
               ["--profile", "cubic"], ["--baud", "0"], ["--baud", "-1"], ["--baud", "57600.5"], ["--baud", "x"],
               ["--baud", "12345"], ["--baud", "nan"], ["--port", ""], ["--port", "\x00"], ["--port", "a\nb"],
               ["--port", "/dev/ttyUSB-robokin-missing"], ["--port", "/dev/null"], ["--realtime"],
               ["--backend", "nope"], ["--bogus"], ["--port"], ["--duration"]]  # fmt: skip
FLAGS_OK = [["--json"], ["--deg"], ["--json", "--json"], ["--deg", "--deg"], ["--backend", "dynamixel"]]
TOOL_AT_ZERO = ("0.286", "0", "0.2045")  # the tool at q = 0 (m)


@pytest.fixture(scope="module")
def motion_bus(cli_env: Path) -> Iterator[DxlEmulator]:
    """The emulated OMX, connected once (torque on, holding): a later connect writes no goal."""
    with DxlEmulator() as emu:
        with DynamixelBackend(OMX, port=emu.port, retries=4):
            pass
        yield emu
        assert_every_goal_within_limits(emu)


def _teleport_home(emu: DxlEmulator) -> None:
    """Put the emulated arm back at 0 rad and the gripper at 0 m (after a command that moved it)."""
    assert wait_still(emu, emu.servos)
    with emu.lock:
        for servo in emu.servos.values():
            servo.set("goal_position", 2048)
            servo.set("present_position", 2048)


def _printed_joints(out: str, as_json: bool) -> np.ndarray:
    if as_json:
        return np.array(json.loads(out)["q"])
    m = re.search(r"^joints\s+\(([^)]*)\)( rad)?", out, re.M)
    assert m, out
    values = [v.strip() for v in m.group(1).split(",")]
    return np.array([math.radians(float(v[:-1])) if v.endswith("°") else float(v) for v in values])


def _check_motion(entry: str, argv: list[str], emu: DxlEmulator) -> tuple[int, str, str]:
    first = emu.packets
    code, out, err = invoke(argv)
    bad = problems(code, out, err)
    moved = writes_after(emu, first) if code != 0 else goals_outside_limits(emu)
    _reliability.fuzzed(entry, tracebacks=int(bool(bad)), unexpected_motions=moved)
    assert not bad, (argv, code, bad)
    assert not moved, (argv, code, "goals written by a refused command", err)
    if code == 0 and "usage:" not in out:
        # a correct answer: the arm stands where robokin says, holding (goal = present)
        assert wait_still(emu, emu.servos)
        as_json = "--json" in argv
        if entry.startswith("gripper"):
            reached = json.loads(out)["gripper_joint"] if as_json else float(re.findall(r"at (\S+) mm", out)[0]) / 1000
            g = (emu[15].get("present_position") - 2048) / TICKS_PER_RAD * -0.015
            assert abs(reached - g) < 2e-4, (argv, out, g)
        else:
            q = np.array([(emu[i].get("present_position") - 2048) / TICKS_PER_RAD for i in (11, 12, 13, 14)])
            np.testing.assert_allclose(_printed_joints(out, as_json), q, atol=2e-3)
            assert all(emu[i].get("goal_position") == emu[i].get("present_position") for i in (11, 12, 13, 14))
        if any(s.get("present_position") != 2048 for s in emu.servos.values()):
            _teleport_home(emu)
    return code, out, err


def _motion_case(command: str) -> st.SearchStrategy[list[str]]:
    """A command that would leave the arm where it stands, then mutated: a value replaced by a bad
    one, bad or repeated options, words dropped or added."""
    value = st.one_of(st.sampled_from(NEUTRAL), st.sampled_from(BAD), st.sampled_from(BAD), st.text(max_size=4))

    @st.composite
    def case(draw: st.DrawFn) -> list[str]:
        flags = draw(st.lists(st.sampled_from(FLAGS_OK), max_size=2))
        words: list[str]
        if command == "move":
            mm = draw(st.booleans())
            seed = [f"{float(v) * 1000:g}" if mm else v for v in TOOL_AT_ZERO] + ["0"]
            words = [*seed, *(["--mm"] if mm else []), *(["--line"] if draw(st.booleans()) else [])]
        elif command == "joints":
            words = ["0", "0", "0", "0"]
        elif command == "home":
            words = [draw(st.sampled_from(["zero", "nowhere", "", "Zero", " zero", "zero zero", "home\n"]))]
        else:
            words = ["0", *(["--mm"] if draw(st.booleans()) else [])]
        k = draw(st.integers(min_value=0, max_value=len(words) - 1))
        if words and draw(st.booleans()):
            words[k] = draw(value)  # one value bad
        if command != "home" and draw(st.integers(min_value=0, max_value=3)) == 0:  # (home alone: a 2 s move)
            words = words[:k] + words[k + 1 :]  # one dropped
        if draw(st.integers(min_value=0, max_value=3)) == 0:
            words.append(draw(value))  # one too many
        options = draw(st.one_of(st.just([]), st.lists(st.sampled_from(BAD_OPTIONS), min_size=1, max_size=2)))
        return [command, "--backend", "dynamixel", "--port", "<bus>", *words,
                *(w for f in flags for w in f), *(w for o in options for w in o)]  # fmt: skip

    return case()


def _motion_fuzz(command: str, examples: int) -> Any:
    @settings(SETTINGS, max_examples=examples)
    @given(argv=_motion_case(command))
    def test(motion_bus: DxlEmulator, argv: list[str]) -> None:
        argv = [motion_bus.port if a == "<bus>" else a for a in argv]
        _check_motion(f"{command} (dynamixel)", argv, motion_bus)

    test.__name__ = f"test_fuzz_{command}_on_the_dynamixel_backend_writes_no_goal_when_refused"
    return test


for _command, _examples in (("move", 70), ("joints", 60), ("home", 30), ("gripper", 50)):
    _t = _motion_fuzz(_command, _examples)
    globals()[_t.__name__] = _t
del _t, _command, _examples


# ---------------------------------------------------------------------- the backend's own options
option_values = st.one_of(
    st.sampled_from([0, -1, 0.5, 1, 2, 100.0, 1e-300, 1e300, 1e12, 1001, 10**30, True, False, None, "x", "1", [], 2.5]),
    st.sampled_from([math.nan, math.inf, -math.inf, -0.0, np.float32(0.5), np.int64(3), np.float64(-2.0)]),
)
BAUDS = [None, 1_000_000, 1e6, 1_000_000.5, np.int64(1_000_000), 12345, 0, -1, math.nan, "1000000", True, 10**30]


@settings(SETTINGS, max_examples=80)
@given(
    port=st.sampled_from(
        ["<bus>", "<bus>", "<bus>", "", " ", "\x00", "a\nb", "/dev/null", "/nonexistent", 7, b"/dev/x"]
    ),
    baudrate=st.sampled_from(BAUDS),
    options=st.dictionaries(
        st.sampled_from(
            [
                "rate",
                "tolerance",
                "settle_timeout",
                "max_lag",
                "profile_velocity_factor",
                "profile_acceleration_factor",
                "retries",
            ]
        ),
        option_values,
        max_size=3,
    ),
)
def test_fuzz_dynamixel_backend_options_are_refused_in_one_line_before_anything_moves(
    motion_bus: DxlEmulator, port: Any, baudrate: Any, options: dict[str, Any]
) -> None:
    emu = motion_bus
    first = emu.packets
    kwargs = dict(options, port=emu.port if port == "<bus>" else port, baudrate=baudrate)
    entry = "DynamixelBackend(...) options"
    try:
        b = DynamixelBackend(OMX, **kwargs)
        try:
            b.connect()
            b.read_joints()
        finally:
            b.close()
    except robokin.RobokinError as e:
        moved = writes_after(emu, first)
        _reliability.fuzzed(entry, unexpected_motions=moved)
        assert "\n" not in str(e) and str(e) and not moved, (kwargs, str(e), moved)
        return
    except Exception as e:
        _reliability.fuzzed(entry, tracebacks=1)
        raise AssertionError(f"{kwargs}: {type(e).__name__}: {e}") from e
    moved = writes_after(emu, first)  # connecting to a holding arm writes no goal, switches no torque on
    _reliability.fuzzed(entry, unexpected_motions=moved)
    assert not moved, kwargs
