"""Camera streams of a session log: the encoders (H.264 as foxglove.CompressedVideo; JPEG or PNG as
foxglove.CompressedImage), the decoder, and the PSNR that bounds what H.264 and JPEG lose.

H.264 is libx264 (PyAV's bundled ffmpeg) with zero latency and no B-frames, so every message holds
exactly one frame, decodable in order from the stream's first keyframe: a log cut off by a crash
still decodes every frame before the cut. A keyframe (with its SPS/PPS) every
H264_KEYFRAME_INTERVAL frames bounds how far Foxglove decodes back to show a seeked-to frame. The
RGB <-> YUV 4:2:0 conversion is done here (BT.601 limited range, chroma averaged over each 2 x 2
block and interpolated back bilinearly, element-wise in float64 so the bytes are the same on
every machine), not by swscale, whose nearest-neighbour chroma costs about 1 dB. The stream says so
in its VUI, so other decoders (Foxglove's) show the right colours.
"""

from __future__ import annotations

import fractions
import io
from collections.abc import Sequence
from typing import Protocol

import av
import numpy as np
from PIL import Image

from pipeline.sessionlog.format import H264_CRF, H264_KEYFRAME_INTERVAL, H264_PRESET, IMAGE_CODECS, JPEG_QUALITY, PNG_LEVEL
from pipeline.sessionlog.schemas import IMAGE_SCHEMA, VIDEO_SCHEMA

_KR, _KB = 0.299, 0.114  # BT.601 luma weights of red and blue
_KG = 1.0 - _KR - _KB
_X264_PARAMS = (
    f"keyint={H264_KEYFRAME_INTERVAL}:min-keyint={H264_KEYFRAME_INTERVAL}:scenecut=0:bframes=0:"
    "chromaloc=1:colormatrix=smpte170m:colorprim=bt709:transfer=iec61966-2-1:range=tv"
)  # chromaloc=1: chroma sits at the centre of its 2 x 2 block, as rgb_to_yuv420 averages it


class ImageEncoder(Protocol):
    schema: str  # the camera channel's schema
    format: str  # the message's `format` field

    def check(self, image: np.ndarray) -> np.ndarray:
        """The image as (H, W, 3) uint8, or ValueError if this stream cannot take it (nothing changes)."""
        ...

    def encode(self, image: np.ndarray) -> bytes: ...

    def describe(self) -> str: ...


def image_encoder(codec: str) -> ImageEncoder:
    """A fresh encoder for one camera stream: "h264", "jpeg" or "png" (IMAGE_CODECS)."""
    if codec == "h264":
        return H264Encoder()
    if codec in ("jpeg", "png"):
        return StillEncoder(codec)
    raise ValueError(f"unknown image codec {codec!r}; known: {', '.join(IMAGE_CODECS)}")


def _rgb(image: np.ndarray) -> np.ndarray:
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"camera image: expected (H, W, 3) RGB, got shape {a.shape}")
    return np.ascontiguousarray(a, dtype=np.uint8)


# ---------------------------------------------------------------- colour


def rgb_to_yuv420(image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H, W, 3) uint8 RGB, H and W even -> Y (H, W), U and V (H/2, W/2) uint8, BT.601 limited range."""
    x = image.astype(np.float64)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    y = _KR * r + _KG * g + _KB * b
    cb = (b - y) * (0.5 / (1.0 - _KB))
    cr = (r - y) * (0.5 / (1.0 - _KR))
    h, w = y.shape

    def box(c: np.ndarray) -> np.ndarray:
        c = c.reshape(h // 2, 2, w // 2, 2)
        return (c[:, 0, :, 0] + c[:, 0, :, 1] + c[:, 1, :, 0] + c[:, 1, :, 1]) * 0.25

    def u8(v: np.ndarray) -> np.ndarray:
        return np.clip(np.rint(v), 0, 255).astype(np.uint8)

    return u8(16.0 + y * (219.0 / 255.0)), u8(128.0 + box(cb) * (224.0 / 255.0)), u8(128.0 + box(cr) * (224.0 / 255.0))


def _upsample(c: np.ndarray) -> np.ndarray:
    """(h, w) chroma -> (2h, 2w): bilinear from centre-sited samples (output i sits at chroma i/2 - 1/4)."""

    def along(a: np.ndarray, axis: int) -> np.ndarray:
        n = a.shape[axis]
        prev = np.take(a, np.clip(np.arange(n) - 1, 0, n - 1), axis=axis)
        nxt = np.take(a, np.clip(np.arange(n) + 1, 0, n - 1), axis=axis)
        out = np.stack([0.75 * a + 0.25 * prev, 0.75 * a + 0.25 * nxt], axis=axis + 1)
        return out.reshape(*a.shape[:axis], 2 * n, *a.shape[axis + 1 :])

    return along(along(c, 0), 1)


def yuv420_to_rgb(y: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The inverse of rgb_to_yuv420: Y (H, W), U and V (H/2, W/2) uint8 -> (H, W, 3) uint8 RGB."""
    luma = (y.astype(np.float64) - 16.0) * (255.0 / 219.0)
    cb = (_upsample(u.astype(np.float64)) - 128.0) * (255.0 / 224.0)
    cr = (_upsample(v.astype(np.float64)) - 128.0) * (255.0 / 224.0)
    r = luma + cr * (2.0 - 2.0 * _KR)
    b = luma + cb * (2.0 - 2.0 * _KB)
    g = (luma - _KR * r - _KB * b) / _KG
    return np.clip(np.rint(np.stack([r, g, b], axis=-1)), 0, 255).astype(np.uint8)


def _pad_even(image: np.ndarray) -> np.ndarray:
    """4:2:0 needs even sizes: an odd height or width gets its last row or column repeated."""
    h, w = image.shape[:2]
    return np.pad(image, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge") if h % 2 or w % 2 else image


# ---------------------------------------------------------------- encoders


class H264Encoder:
    """One camera's H.264 stream: `encode` takes each frame and returns its one Annex B access unit."""

    schema, format = VIDEO_SCHEMA, "h264"

    def __init__(self) -> None:
        self._ctx: av.video.codeccontext.VideoCodecContext | None = None
        self._shape: tuple[int, ...] | None = None
        self._n = 0

    def describe(self) -> str:
        return f"libx264 crf={H264_CRF} preset={H264_PRESET} tune=zerolatency {_X264_PARAMS} yuv420p"

    def check(self, image: np.ndarray) -> np.ndarray:
        image = _rgb(image)
        if self._shape is not None and image.shape != self._shape:
            raise ValueError(f"camera image changed size from {self._shape} to {image.shape} within one H.264 stream")
        return image

    def encode(self, image: np.ndarray) -> bytes:
        image = self.check(image)
        self._shape = image.shape
        image = _pad_even(image)
        h, w = image.shape[:2]
        if self._ctx is None:
            ctx = av.CodecContext.create("libx264", "w")
            ctx.width, ctx.height, ctx.pix_fmt = w, h, "yuv420p"
            ctx.time_base = fractions.Fraction(1, 30)  # frames are numbered; the log's clock is log_time
            # one thread: the same bytes on every run and machine (and the collection already uses every core)
            ctx.options = {"crf": str(H264_CRF), "preset": H264_PRESET, "tune": "zerolatency", "threads": "1",
                           "x264-params": _X264_PARAMS}  # fmt: skip
            self._ctx = ctx
        y, u, v = rgb_to_yuv420(image)
        frame = av.VideoFrame.from_ndarray(np.concatenate([y.ravel(), u.ravel(), v.ravel()]).reshape(h * 3 // 2, w), format="yuv420p")
        frame.pts = self._n
        self._n += 1
        packets = self._ctx.encode(frame)
        if len(packets) != 1:  # zero latency, no B-frames: one frame in, one access unit out
            raise RuntimeError(f"libx264 returned {len(packets)} packets for frame {self._n - 1}, expected 1")
        return bytes(packets[0])


class StillEncoder:
    """JPEG (lossy, every frame on its own) or PNG (lossless, the archival choice) per frame."""

    schema = IMAGE_SCHEMA

    def __init__(self, fmt: str) -> None:
        self.format = fmt

    def describe(self) -> str:
        return f"JPEG quality={JPEG_QUALITY} 4:4:4" if self.format == "jpeg" else f"PNG level={PNG_LEVEL}"

    def check(self, image: np.ndarray) -> np.ndarray:
        return _rgb(image)

    def encode(self, image: np.ndarray) -> bytes:
        buf = io.BytesIO()
        im = Image.fromarray(_rgb(image), "RGB")
        if self.format == "jpeg":
            im.save(buf, format="JPEG", quality=JPEG_QUALITY, subsampling=0)
        else:
            im.save(buf, format="PNG", compress_level=PNG_LEVEL)
        return buf.getvalue()


# ---------------------------------------------------------------- decoding


def decode_images(fmt: str, payloads: Sequence[bytes], shape: tuple[int, int] | None = None) -> list[np.ndarray]:
    """Every frame of one camera stream, in order: (H, W, 3) uint8 RGB per message `data`.

    fmt: the messages' `format` ("h264", "jpeg", "png"). An H.264 stream is decoded from its first
    message on, one frame per message; `shape` (H, W) crops frames that were padded to even sizes.
    Raises ValueError naming the message that does not decode.
    """
    if fmt == "h264":
        frames = _decode_h264(payloads)
    elif fmt in ("jpeg", "png"):
        frames = []
        for i, data in enumerate(payloads):
            try:
                with Image.open(io.BytesIO(data)) as im:
                    frames.append(np.asarray(im.convert("RGB"), dtype=np.uint8))
            except Exception as e:  # noqa: BLE001 - PIL raises several kinds for a damaged image
                raise ValueError(f"image {i} does not decode as {fmt} ({type(e).__name__}: {e})") from None
    else:
        raise ValueError(f"unknown image format {fmt!r}; known: {', '.join(IMAGE_CODECS)}")
    return frames if shape is None else [f[: shape[0], : shape[1]] for f in frames]


def _decode_h264(payloads: Sequence[bytes]) -> list[np.ndarray]:
    ctx = av.CodecContext.create("h264", "r")
    ctx.thread_count = 1  # frame threads would hold frames back; one thread gives each frame at its packet
    planes: list[np.ndarray] = []
    for i, data in enumerate(payloads):
        try:
            got = ctx.decode(av.Packet(data))
        except av.error.FFmpegError as e:
            raise ValueError(f"H.264 frame {i} does not decode ({e})") from None
        planes += [f.to_ndarray() for f in got]
    planes += [f.to_ndarray() for f in ctx.decode(None)]
    if len(planes) != len(payloads):
        raise ValueError(f"{len(payloads)} H.264 messages decoded to {len(planes)} frames (one each expected)")
    out = []
    for p in planes:
        h, w = p.shape[0] * 2 // 3, p.shape[1]
        flat = p.ravel()
        y, u, v = flat[: h * w], flat[h * w : h * w * 5 // 4], flat[h * w * 5 // 4 :]
        out.append(yuv420_to_rgb(y.reshape(h, w), u.reshape(h // 2, w // 2), v.reshape(h // 2, w // 2)))
    return out


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """Peak signal-to-noise ratio of two uint8 images, dB (inf when identical)."""
    mse = float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))
    return float("inf") if mse == 0 else 10.0 * float(np.log10(255.0**2 / mse))
