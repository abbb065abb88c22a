"""``robokin scan`` and :func:`robokin.backends.dynamixel.scan`: servos found at any baud rate."""

from __future__ import annotations

import importlib
import json

import pytest

from robokin.backends.dynamixel import FoundServo, PortError, scan
from robokin.cli.main import main
from tests.support.dxl_emulator import DxlEmulator

pytestmark = pytest.mark.slow

RATES = ["1000000", "57600"]


@pytest.fixture
def emu():
    with DxlEmulator() as e:
        e[13].set("baud_rate", 1)  # one servo still at the factory 57600
        e[15].set("firmware_version", 46)
        e[14].faults.silent = True
        yield e


def test_scan_finds_every_servo_with_its_model_baud_and_firmware(emu):
    seen: list[int] = []
    found = scan(emu.port, (1_000_000, 57_600), progress=seen.append)
    assert seen == [1_000_000, 57_600]
    assert found == [
        FoundServo(11, 1020, "XM430-W350", 1_000_000, 48),
        FoundServo(12, 1020, "XM430-W350", 1_000_000, 48),
        FoundServo(15, 1020, "XM430-W350", 1_000_000, 46),
        FoundServo(13, 1020, "XM430-W350", 57_600, 48),
    ]


def test_the_scan_command_prints_a_table_and_what_to_fix(emu, capsys):
    assert main(["scan", "--port", emu.port, "--baud", *RATES]) == 0
    out, err = capsys.readouterr()
    assert "scanning" in err and "at 57600 baud" in err
    rows = [line for line in out.splitlines() if "XM430-W350 (1020)" in line]
    assert len(rows) == 4
    assert any("13" in r and "57600" in r and "joint3" in r for r in rows)
    assert "the omx robot file expects ID 14 (joint4), which did not answer" in out
    assert "expects 1000000 baud but servos answered at 57600" in out
    assert "[hardware.dynamixel].baudrate" in out


def test_the_scan_command_prints_json(emu, capsys):
    assert main(["scan", "--port", emu.port, "--baud", "57600", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["port"] == emu.port and data["baudrates"] == [57600]
    assert data["servos"] == [
        {"id": 13, "model_number": 1020, "model": "XM430-W350", "baudrate": 57600, "firmware": 48, "part": "joint3"}
    ]


def test_a_silent_port_is_one_line_and_exit_code_6(emu, capsys):
    assert main(["scan", "--port", emu.port, "--baud", "115200"]) == 6
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"robokin: error: no servo answered on {emu.port} at 115200 baud")
    assert "powered (12 V: the USB adapter alone does not power the servos)" in err[-1]


def test_a_missing_port_is_one_line_and_exit_code_6(capsys):
    assert main(["scan", "--port", "/dev/ttyUSB-robokin-missing", "--baud", "57600"]) == 6
    err = capsys.readouterr().err.strip()
    assert err == (
        "robokin: error: serial port /dev/ttyUSB-robokin-missing does not exist; check that the USB adapter (U2D2) "
        "is plugged in and the port name (ls /dev/ttyUSB* /dev/ttyACM*, or robokin scan)"
    )


def test_a_bad_baud_rate_is_refused(emu):
    with pytest.raises(PortError, match="baud rate 12345 is not one the DYNAMIXEL SDK can set"):
        scan(emu.port, (12345,))


def test_the_default_port_is_the_only_usb_serial_device(tmp_path, monkeypatch):
    scan_module = importlib.import_module("robokin.backends.dynamixel.scan")  # the module, not the function
    monkeypatch.setattr(scan_module, "PORT_PATTERNS", (str(tmp_path / "ttyUSB*"),))
    with pytest.raises(PortError, match=r"no USB serial port found .*plug in the U2D2 adapter or give --port"):
        scan_module.default_port()
    (tmp_path / "ttyUSB0").touch()
    assert scan_module.default_port() == str(tmp_path / "ttyUSB0")
    (tmp_path / "ttyUSB1").touch()
    with pytest.raises(PortError, match=r"several serial ports are present .*choose one with --port"):
        scan_module.default_port()
