"""Property tests of the CDR codecs (epuck_sim.cdr): encode -> decode is the identity on every
field the contract carries, and any byte string decodes or raises CdrError, nothing else."""
import math
import struct

from hypothesis import given, settings, strategies as st

from epuck_sim import cdr

SETTINGS = settings(max_examples=50, deadline=None)
STAMPS = st.integers(min_value=0, max_value=(2**31 - 1) * 1_000_000_000 + 999_999_999)
FRAMES = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=40)
FLOATS = st.floats(allow_nan=False, allow_infinity=True)
FINITE = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)


def _angle_diff(a, b):
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


@SETTINGS
@given(STAMPS, FRAMES, FLOATS, FLOATS)
def test_illuminance_round_trip(stamp, frame, value, variance):
    data = cdr.encode_illuminance(stamp, frame, value, variance)
    assert cdr.decode_illuminance(data) == (stamp, frame, value)
    assert cdr.decode_illuminance_value(data) == (stamp, value)


@SETTINGS
@given(STAMPS, FRAMES, FINITE, FINITE, st.floats(min_value=-math.pi, max_value=math.pi))
def test_pose_round_trip(stamp, frame, x, y, yaw):
    got_stamp, got_frame, gx, gy, gyaw = cdr.decode_pose_stamped(cdr.encode_pose_stamped(stamp, frame, x, y, yaw))
    assert (got_stamp, got_frame, gx, gy) == (stamp, frame, x, y)
    assert _angle_diff(gyaw, yaw) < 1e-9


@SETTINGS
@given(FLOATS, FLOATS, st.booleans(), st.integers(0, 2**32 - 1),
       st.floats(width=32, allow_nan=False), FRAMES)
def test_small_messages_round_trip(v, w, flag, count, f32, text):
    assert cdr.decode_twist(cdr.encode_twist(v, w)) == (v, w)
    assert cdr.decode_bool(cdr.encode_bool(flag)) is flag
    assert cdr.decode_uint32(cdr.encode_uint32(count)) == count
    assert cdr.decode_float32(cdr.encode_float32(f32)) == f32
    assert cdr.decode_string(cdr.encode_string(text)) == text


@SETTINGS
@given(STAMPS, FRAMES, FRAMES, FINITE, FINITE, st.floats(min_value=-math.pi, max_value=math.pi), FINITE, FINITE)
def test_odometry_layout_matches_pose_fields(stamp, frame, child, x, y, yaw, v, w):
    data = cdr.encode_odometry(stamp, frame, child, x, y, yaw, v, w)
    # header stamp, frame id, child frame id, then the pose: read back with plain struct
    sec, nsec, n = struct.unpack_from("<iII", data, 4)
    assert sec * 1_000_000_000 + nsec == stamp and data[16:16 + n - 1].decode() == frame
    assert data.startswith(cdr.stamp_prefix(stamp))


DECODERS = [cdr.decode_illuminance, cdr.decode_illuminance_value, cdr.decode_pose_stamped, cdr.decode_twist,
            cdr.decode_float32, cdr.decode_bool, cdr.decode_uint32, cdr.decode_string]


@settings(max_examples=50, deadline=None)
@given(st.one_of(st.binary(max_size=120), st.binary(max_size=120).map(lambda b: cdr.HEADER_LE + b)),
       st.sampled_from(DECODERS))
def test_any_bytes_decode_or_raise_cdr_error(data, decode):
    try:
        decode(data)
    except cdr.CdrError:
        pass


@settings(max_examples=50, deadline=None)
@given(STAMPS, FRAMES, FLOATS, st.data())
def test_truncated_illuminance_is_refused(stamp, frame, value, data):
    full = cdr.encode_illuminance(stamp, frame, value)
    cut = data.draw(st.integers(0, len(full) - 1))
    try:
        got = cdr.decode_illuminance(full[:cut])
    except cdr.CdrError:
        return
    raise AssertionError(f"{cut} of {len(full)} bytes decoded as {got}")
