"""The virtual e-puck against the protocol notes (shared/notes/epuck-protocol.md), command by
command, with no serial port in between."""

import struct

import pytest

from sim.firmware import BANNER, NOT_FOUND, VirtualEpuck, wrap16


def test_the_banner_is_the_firmwares():
    assert VirtualEpuck().boot() == (
        b"\f\aWELCOME to the SerCom protocol on e-Puck\r\n"
        b'the EPFL education robot type "H" for help\r\n'
    )


@pytest.mark.parametrize("end", [b"\r", b"\n", b"\r\n"])
def test_set_and_read_the_speeds_with_any_line_end(end):
    e = VirtualEpuck()
    assert e.feed(b"D,300,-200" + end) == b"d\r\n"
    assert e.feed(b"E" + end) == b"e,300,-200\r\n"


def test_lowercase_letters_and_leading_line_ends_are_accepted():
    e = VirtualEpuck()
    assert e.feed(b"\r\n\rd,5,6\r") == b"d\r\n"
    assert e.feed(b"e\n") == b"e,5,6\r\n"


def test_speeds_are_clamped_to_a_thousand_steps_a_second():
    e = VirtualEpuck()
    e.feed(b"D,5000,-1500\r")
    assert (e.left, e.right) == (1000, -1000)


def test_a_partly_readable_speed_keeps_what_it_cannot_read():
    e = VirtualEpuck()
    e.feed(b"D,100,200\r")
    assert e.feed(b"D,50,xyz\r") == b"d\r\n"
    assert (e.left, e.right) == (50, 200)  # as the firmware's sscanf leaves it


def test_a_command_split_over_several_writes_is_answered_once_whole():
    e = VirtualEpuck()
    assert e.feed(b"D,1") == b""
    assert e.feed(b"0,2") == b""
    assert e.feed(b"0\r") == b"d\r\n"
    assert (e.left, e.right) == (10, 20)


def test_unknown_commands_get_z():
    e = VirtualEpuck()
    assert e.feed(b"X\r") == NOT_FOUND == b"z,Command not found\r\n"
    assert e.feed(b"#junk\r") == NOT_FOUND
    assert e.unknown == 2


def test_counters_count_whole_steps_and_wrap_at_16_bits():
    e = VirtualEpuck()
    e.feed(b"D,1000,-1000\r")
    assert e.advance(0.0105) == (10, -10)  # 10.5 steps: ten made, half a step pending
    assert e.advance(0.0005) == (1, -1)
    assert e.feed(b"Q\r") == b"q,11,-11\r\n"
    assert e.feed(b"P,32767,-32768\r") == b"p\r\n"
    e.advance(0.002)
    assert e.feed(b"Q\r") == b"q,-32767,32766\r\n"  # past the int16 range: wrapped
    assert wrap16(65536 + 5) == 5


def test_no_watchdog_the_speeds_stay_until_changed():
    e = VirtualEpuck()
    e.feed(b"D,200,200\r")
    for _ in range(100):
        e.advance(1.0)
    assert (e.left, e.right) == (200, 200) and e.counts == [20000, 20000]


def test_ring_body_and_front_leds():
    e = VirtualEpuck()
    assert e.feed(b"L,3,1\r") == b"l\r\n"
    assert e.ring[3] and e.leds == 1 << 3
    e.feed(b"L,3,2\r")  # toggle
    assert not e.ring[3]
    e.feed(b"L,8,1\r")  # 8 and over: all
    assert all(e.ring)
    assert e.feed(b"B,1\r") == b"b\r\n" and e.feed(b"F,1\r") == b"f\r\n"
    assert e.leds == 0x3FF


def test_stop_zeroes_the_speeds_and_turns_the_leds_off():
    e = VirtualEpuck()
    e.feed(b"D,500,500\rL,8,1\rB,1\r")
    assert e.feed(b"S\r") == b"s\r\n"
    assert (e.left, e.right, e.leds) == (0, 0, 0)


def test_reset_answers_r_then_the_banner_and_clears_the_counters():
    e = VirtualEpuck()
    e.feed(b"D,500,500\r")
    e.advance(1.0)
    assert e.feed(b"R\r") == b"r\r\n" + BANNER
    assert (e.left, e.right, e.counts) == (0, 0, [0, 0])


def test_version_sensors_and_help():
    e = VirtualEpuck()
    assert e.feed(b"V\r").startswith(b"v,Version")
    assert e.feed(b"N\r") == b"n,0,0,0,0,0,0,0,0\r\n"
    assert e.feed(b"O\r").startswith(b"o,")
    assert b'"D"' in e.feed(b"H\r")


def _binary(letter: str) -> bytes:
    return bytes([0x100 - ord(letter)])


def test_binary_commands_answer_in_one_block_at_the_terminator():
    e = VirtualEpuck()
    assert _binary("D") == b"\xbc"
    block = _binary("D") + struct.pack("<hh", 300, -2000) + _binary("E") + _binary("Q")
    assert e.feed(block) == b""  # nothing until the 0x00
    assert e.feed(b"\x00") == struct.pack("<hhhh", 300, -1000, 0, 0)
    assert e.feed(_binary("N") + b"\x00") == bytes(16)
    assert e.feed(_binary("D") + b"\x00\x00\x00\x00" + b"\x00") == b""  # zeros as arguments
    assert (e.left, e.right) == (0, 0)


def test_binary_leds_counters_and_back_to_ascii():
    e = VirtualEpuck()
    e.feed(_binary("L") + bytes([2, 1]) + _binary("P") + struct.pack("<hh", 7, -7) + b"\x00")
    assert e.ring[2] and e.counts == [7, -7]
    assert e.feed(b"E\r") == b"e,0,0\r\n"  # ASCII again after the terminator


def test_a_binary_command_without_terminator_swallows_the_next_ascii_line():
    e = VirtualEpuck()
    assert e.feed(_binary("E") + b"D,100,100\r") == b""  # still in binary mode: skipped
    assert (e.left, e.right) == (0, 0)
    assert e.feed(b"\x00") == struct.pack("<hh", 0, 0)


def test_an_endless_line_is_cut_not_kept_for_ever():
    e = VirtualEpuck()
    out = e.feed(b"D" * 1000)
    assert out.count(NOT_FOUND) == 0 and len(e._buffer) < 100


def test_a_nul_between_commands_is_skipped_as_the_firmware_does():
    e = VirtualEpuck()
    assert e.feed(b"\x00D,5,5\r") == b"d\r\n"
    assert (e.left, e.right) == (5, 5)


def test_digits_python_knows_but_the_firmware_does_not_are_not_numbers():
    e = VirtualEpuck()
    e.feed(b"D,7,8\r")
    assert e.feed("D,²,³\r".encode("latin-1")) == b"d\r\n"  # no crash, nothing read
    assert (e.left, e.right) == (7, 8)
