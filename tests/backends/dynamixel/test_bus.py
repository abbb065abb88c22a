"""The emulator speaks DYNAMIXEL Protocol 2.0 as the real SDK does: CRC, stuffing, control table, baud.

Every exchange here goes through the unmodified ``dynamixel-sdk`` over a pseudo-terminal.
"""

from __future__ import annotations

import random

import dynamixel_sdk as sdk
import pytest

from robokin.backends.dynamixel import Bus, ServoRefusedError
from robokin.backends.dynamixel import control_table as ct
from tests.support.dxl_emulator import (
    ALERT,
    DxlEmulator,
    crc16,
    encode,
    parse,
    status_packet,
    stuff,
    unstuff,
)


@pytest.fixture
def emu():
    with DxlEmulator() as e:
        yield e


@pytest.fixture
def bus(emu):
    b = Bus(emu.port, 1_000_000, names={11: "joint1", 12: "joint2"}, retries=4)
    b.open()
    yield b
    b.close()


# ---------------------------------------------------------------------------------- wire format
def test_packets_match_the_published_protocol_examples():
    # ROBOTIS e-Manual, Protocol 2.0: ping ID 1, and read 4 bytes at 132 (Present Position) of ID 1
    assert encode(1, bytes([0x01])) == bytes.fromhex("FF FF FD 00 01 03 00 01 19 4E")
    assert encode(1, bytes([0x02, 0x84, 0x00, 0x04, 0x00])) == bytes.fromhex(
        "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"
    )
    assert crc16(b"123456789") == 0xFEE8  # the CRC-16/BUYPASS check value: polynomial 0x8005, no reflection


def test_the_crc_agrees_with_the_sdk_on_random_packets():
    rng = random.Random(5)
    handler = sdk.PacketHandler(2.0)
    for _ in range(300):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 60)))
        assert crc16(data) == handler.updateCRC(0, list(data), len(data))


def test_byte_stuffing_round_trips_and_matches_the_sdk():
    handler = sdk.PacketHandler(2.0)
    body = bytes([0x03, 0x70, 0x00, 0xFF, 0xFF, 0xFD, 0x00, 0xFF, 0xFF, 0xFD])
    assert stuff(body) == bytes([0x03, 0x70, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x00, 0xFF, 0xFF, 0xFD, 0xFD])
    assert unstuff(stuff(body)) == body
    # the SDK stuffs the same packet the same way, and its CRC (over the stuffed bytes) matches ours
    packet = [0xFF, 0xFF, 0xFD, 0x00, 0x0B, *(len(body) + 2).to_bytes(2, "little"), *body, 0, 0]
    sdk_packet = handler.addStuffing(packet)
    sdk_packet[-2:] = handler.updateCRC(0, sdk_packet, len(sdk_packet) - 2).to_bytes(2, "little")
    assert bytes(sdk_packet) == encode(0x0B, body)
    rng = random.Random(11)
    for _ in range(200):
        raw = bytes(rng.choice((0xFF, 0xFD, 0x00, 0x42)) for _ in range(rng.randrange(1, 30)))
        assert unstuff(stuff(raw)) == raw


def test_the_parser_skips_noise_and_flags_a_bad_crc():
    good = encode(12, bytes([0x01]))
    bad = bytearray(encode(13, bytes([0x01])))
    bad[-1] ^= 0xFF
    buffer = bytearray(b"\x00\xff\x12" + good + bytes(bad) + good[:5])
    first, second = parse(buffer), parse(buffer)
    assert first is not None and (first.dxl_id, first.instruction, first.crc_ok) == (12, 0x01, True)
    assert second is not None and (second.dxl_id, second.crc_ok) == (13, False)
    assert parse(buffer) is None and bytes(buffer) == good[:5]  # an incomplete packet waits for its end
    assert status_packet(12, ALERT)[8] == 0x80


# ---------------------------------------------------------------------------------- through the SDK
def test_ping_reports_the_xm430_model_and_an_unknown_id_is_silent(emu, bus):
    assert bus.ping(11) == 1020
    assert bus.find(99) is None
    assert bus.read(11, ct.FIRMWARE_VERSION) == 48


def test_a_status_packet_that_needs_stuffing_reaches_the_sdk_intact(emu, bus):
    s = emu[12]
    with emu.lock:
        s.frozen = True
        s.set("present_current", -1)  # FF FF
        s.set("present_velocity", -3)  # FD FF FF FF: "FF FF FD" across the two items
        s.set("present_position", 2100)
    replies = bus.sync_read(ct.STATE_START, ct.STATE_LENGTH, [12])
    data, error = replies[12]
    assert error == 0
    o = 126 - ct.STATE_START
    assert int.from_bytes(data[o : o + 2], "little", signed=True) == -1
    assert int.from_bytes(data[o + 2 : o + 6], "little", signed=True) == -3
    assert int.from_bytes(data[o + 6 : o + 10], "little", signed=True) == 2100
    assert any(b"\xff\xff\xfd\xfd" in p for p in emu.sent)  # it really went stuffed on the wire


def test_an_instruction_that_needs_stuffing_is_unstuffed_by_the_emulator(emu, bus):
    # 0x00FDFFFF is sent as FF FF FD 00 and stuffed by the SDK; the servo sees the value and refuses
    # it as out of range (not as a CRC or length error)
    with pytest.raises(ServoRefusedError, match="out of the item's range") as info:
        bus.write(11, ct.PROFILE_VELOCITY, 0x00FDFFFF)
    assert info.value.error == 4
    seen = emu.writes_to(11, ct.PROFILE_VELOCITY.address)  # more than one if a reply was lost and retried
    assert seen and all(w.data == bytes([0xFF, 0xFF, 0xFD, 0x00]) and w.error == 4 for w in seen)


def test_eeprom_is_locked_while_the_torque_is_on(emu, bus):
    bus.write(11, ct.TORQUE_ENABLE, 1)
    with pytest.raises(ServoRefusedError, match="EEPROM items need the torque off") as info:
        bus.write(11, ct.OPERATING_MODE, 5)
    assert info.value.error == 7
    assert emu[11].get("operating_mode") == 3
    bus.write(11, ct.TORQUE_ENABLE, 0)
    bus.write(11, ct.OPERATING_MODE, 5)
    assert emu[11].get("operating_mode") == 5


def test_read_only_items_and_goals_beyond_the_limit_registers_are_refused(emu, bus):
    with pytest.raises(ServoRefusedError, match="cannot be written"):
        bus.write(12, ct.PRESENT_POSITION, 100)
    bus.write(12, ct.MAX_POSITION_LIMIT, 3000)
    with pytest.raises(ServoRefusedError, match=r"ID 12 \(joint2\) refused writing 3001 to Goal Position"):
        bus.write(12, ct.GOAL_POSITION, 3001)
    bus.write(12, ct.GOAL_POSITION, 3000)


def test_a_servo_at_another_baud_ignores_the_bus_until_the_port_matches(emu, bus):
    emu[13].set("baud_rate", 1)  # 57600
    assert bus.find(13) is None
    assert emu.ignored_wrong_baud > 0
    bus.set_baudrate(57_600)
    assert bus.ping(13) == 1020
    assert emu.last_line_speed == 57_600  # read with termios on the emulator's side
    assert bus.find(11) is None


def test_sync_write_and_sync_read_many_servos(emu, bus):
    ids = [11, 12, 13, 14]
    for i in ids:
        bus.write(i, ct.TORQUE_ENABLE, 1)
    bus.sync_write(ct.GOAL_POSITION, {11: 2000, 12: 2100, 13: 2200, 14: 2300})
    assert emu.wait_until(lambda: [emu[i].get("goal_position") for i in ids] == [2000, 2100, 2200, 2300])
    assert emu.wait_until(lambda: all(emu[i].get("present_position") == emu[i].get("goal_position") for i in ids))
    replies = bus.sync_read(ct.PRESENT_POSITION.address, 4, [*ids, 15])
    assert {i: int.from_bytes(d, "little") for i, (d, _) in replies.items()} == {
        11: 2000,
        12: 2100,
        13: 2200,
        14: 2300,
        15: 2048,
    }
    assert [w.via for w in emu.writes_to(12, ct.GOAL_POSITION.address)] == ["sync_write"]


def test_reboot_clears_a_hardware_error_and_the_alert_bit(emu, bus):
    emu[12].fail(1 << 5)
    (_, error) = bus.sync_read(ct.HARDWARE_ERROR_STATUS.address, 1, [12])[12]
    assert error & ct.ALERT_BIT
    bus.reboot(12)
    assert bus.read(12, ct.HARDWARE_ERROR_STATUS) == 0
    (_, error) = bus.sync_read(ct.HARDWARE_ERROR_STATUS.address, 1, [12])[12]
    assert error == 0


def test_the_motion_follows_the_profile_velocity(emu, bus):
    bus.write(11, ct.PROFILE_VELOCITY, 100)  # 22.9 rpm = 1563 ticks/s
    bus.write(11, ct.TORQUE_ENABLE, 1)
    bus.write(11, ct.GOAL_POSITION, 2048 + 1000)
    assert emu.wait_until(lambda: emu[11].get("moving") == 1)
    assert emu.wait_until(lambda: emu[11].get("present_position") >= 2048 + 500)
    v = bus.read(11, ct.PRESENT_VELOCITY)
    assert 90 <= v <= 100
    assert emu.wait_until(lambda: emu[11].get("present_position") == 3048 and emu[11].get("moving") == 0)
