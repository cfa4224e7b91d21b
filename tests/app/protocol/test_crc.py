"""CRC-16/CCITT-FALSE against its catalogue check value and properties."""

from app.protocol.crc import crc16_ccitt_false


def test_catalogue_check_value() -> None:
    assert crc16_ccitt_false(b"123456789") == 0x29B1


def test_empty_input_is_the_init_value() -> None:
    assert crc16_ccitt_false(b"") == 0xFFFF


def test_running_crc_equals_one_shot() -> None:
    data = bytes(range(200))
    assert crc16_ccitt_false(data[120:], crc=crc16_ccitt_false(data[:120])) == crc16_ccitt_false(
        data
    )


def test_every_single_bit_flip_changes_the_crc() -> None:
    data = bytearray(b"\x01\x03\x07" + bytes(range(40)))
    reference = crc16_ccitt_false(data)
    for i in range(len(data) * 8):
        flipped = bytearray(data)
        flipped[i // 8] ^= 1 << (i % 8)
        assert crc16_ccitt_false(flipped) != reference
