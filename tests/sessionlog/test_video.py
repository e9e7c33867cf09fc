"""Camera codecs and tensors of a session log: H.264 one frame per message with keyframes, no B-frames,
within the PSNR bound, decodable up to a cut; JPEG and PNG; tensors bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.sessionlog.format import H264_KEYFRAME_INTERVAL, IMAGE_PSNR_BOUND_DB, tensor_from_message, tensor_message
from pipeline.sessionlog.video import decode_images, image_encoder, psnr, rgb_to_yuv420, yuv420_to_rgb

HW = (96, 128)  # the sim's camera size (sim.image_height, sim.image_width)


def render_like(k: int, hw: tuple[int, int] = HW, seed: int = 0) -> np.ndarray:
    """A shaded floor, a red block with anti-aliased edges sliding a pixel a frame, faint noise."""
    h, w = hw
    gen = np.random.default_rng(seed + k)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    floor = np.stack([60 + yy, 90 + 0.5 * (yy + xx), 120 + 0.8 * xx], axis=-1)
    x0 = 4 + k % (w - 30)

    def inside(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
        return np.clip(np.minimum(a - lo, hi - a) / 2 + 0.5, 0, 1)

    block = (inside(yy, h / 4, h / 2) * inside(xx, x0, x0 + 20))[..., None]
    img = floor * (1 - block) + np.array([200.0, 40.0, 30.0]) * block + gen.normal(0, 1.0, floor.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def nal_units(access_unit: bytes) -> list[bytes]:
    """The NAL units of an Annex B access unit (start codes 00 00 01 / 00 00 00 01)."""
    parts = access_unit.split(b"\x00\x00\x01")
    return [p.rstrip(b"\x00") for p in parts[1:] if p]


def slice_type(nal: bytes) -> int:
    """slice_type % 5 of a slice NAL (0 P, 1 B, 2 I): the second exp-Golomb number of its header."""
    bits = "".join(f"{b:08b}" for b in nal[1:8])
    pos, values = 0, []
    for _ in range(2):
        zeros = bits.index("1", pos) - pos
        values.append(int(bits[pos + zeros : pos + 2 * zeros + 1], 2) - 1)
        pos += 2 * zeros + 1
    return values[1] % 5


@pytest.fixture(scope="module")
def stream() -> tuple[list[np.ndarray], list[bytes]]:
    enc = image_encoder("h264")
    frames = [render_like(k) for k in range(H264_KEYFRAME_INTERVAL + 30)]
    return frames, [enc.encode(f) for f in frames]


def test_h264_is_one_decodable_frame_per_message_with_keyframes_and_no_b_frames(stream) -> None:
    frames, packets = stream
    assert len(packets) == len(frames)
    for k, au in enumerate(packets):
        types = [n[0] & 0x1F for n in nal_units(au)]
        slices = [n for n in nal_units(au) if n[0] & 0x1F in (1, 5)]
        if k % H264_KEYFRAME_INTERVAL == 0:  # an IDR with its SPS and PPS: Foxglove can start here
            assert {7, 8, 5} <= set(types), (k, types)
        else:
            assert 5 not in types and 7 not in types, (k, types)
        assert len(slices) == 1 and slice_type(slices[0]) != 1, (k, types)  # one slice, never a B-slice
    import av

    dec = av.CodecContext.create("h264", "r")
    dec.thread_count = 1
    assert all(len(dec.decode(av.Packet(au))) == 1 for au in packets)  # every message gives its frame at once


def test_h264_stays_within_the_psnr_bound(stream) -> None:
    frames, packets = stream
    got = decode_images("h264", packets)
    values = [psnr(a, b) for a, b in zip(frames, got, strict=True)]
    assert min(values) >= IMAGE_PSNR_BOUND_DB and np.median(values) < 60  # lossy, and within the bound
    assert sum(map(len, packets)) < 0.03 * sum(f.nbytes for f in frames)  # and small: > 30x


def test_a_cut_stream_decodes_every_frame_before_the_cut(stream) -> None:
    _, packets = stream
    full = decode_images("h264", packets)
    cut = H264_KEYFRAME_INTERVAL + 7  # mid-GOP, as a crash would leave it
    part = decode_images("h264", packets[:cut])
    assert len(part) == cut and all(np.array_equal(a, b) for a, b in zip(part, full[:cut], strict=True))
    with pytest.raises(ValueError, match="H.264 frame 1 does not decode|decoded to"):
        decode_images("h264", [packets[0], b"\x00\x00\x00\x01\x41garbage"])


def test_odd_sizes_are_padded_for_h264_and_cropped_back() -> None:
    enc = image_encoder("h264")
    frames = [render_like(k, (47, 63)) for k in range(5)]
    packets = [enc.encode(f) for f in frames]
    got = decode_images("h264", packets, shape=(47, 63))
    assert got[0].shape == (47, 63, 3) and min(psnr(a, b) for a, b in zip(frames, got, strict=True)) >= IMAGE_PSNR_BOUND_DB
    with pytest.raises(ValueError, match="changed size"):
        enc.check(render_like(0, (48, 64)))


@pytest.mark.parametrize("codec", ["jpeg", "png"])
def test_still_codecs(codec: str) -> None:
    enc = image_encoder(codec)
    frames = [render_like(k) for k in range(3)]
    got = decode_images(enc.format, [enc.encode(f) for f in frames])
    values = [psnr(a, b) for a, b in zip(frames, got, strict=True)]
    assert enc.schema == "foxglove.CompressedImage"
    assert min(values) >= IMAGE_PSNR_BOUND_DB if codec == "jpeg" else values == [math.inf] * 3


def test_colour_conversion_is_near_exact_on_flat_colours() -> None:
    for rgb in [(0, 0, 0), (255, 255, 255), (200, 40, 30), (12, 200, 99)]:
        img = np.broadcast_to(np.array(rgb, np.uint8), (8, 10, 3)).copy()
        back = yuv420_to_rgb(*rgb_to_yuv420(img))
        assert np.abs(back.astype(int) - img).max() <= 2, rgb


def test_tensors_round_trip_bit_for_bit() -> None:
    gen = np.random.default_rng(0)
    raw = gen.normal(size=(5, 10, 12, 3)).astype(np.float32)
    raw[1:4] = 0.0  # sparse, as off-contact taxels are
    raw[0, 0, 0] = (-0.0, np.nan, np.inf)
    raw[0, 0, 1] = (np.float32(1e-45), -np.inf, np.finfo(np.float32).max)  # a denormal and the extremes
    for a in (raw, np.zeros(5, np.float32), np.arange(15, dtype=np.float32).reshape(5, 3), np.zeros((0, 3), np.float32)):
        msg = tensor_message(123, a)
        back = tensor_from_message(type(msg).FromString(msg.SerializeToString()))
        assert back.dtype == np.float32 and back.shape == a.shape and back.tobytes() == a.tobytes()
    msg = tensor_message(0, raw)
    assert len(msg.data) == 4 * np.count_nonzero(raw.view(np.uint32)) < raw.nbytes / 2  # only the nonzero elements
    msg.data = msg.data[:-4]
    with pytest.raises(ValueError, match="data bytes"):
        tensor_from_message(msg)
