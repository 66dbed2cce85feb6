"""viewer.video: GIF and MP4 files written frame by frame, read back here."""
import numpy as np
import pytest
from PIL import Image

from precompute.errors import InputError
from viewer.video import AnimationWriter, check_output, even_frame


def read_mp4(path):
    """(F, H, W, 3) uint8 frames and the frames per second of an MP4, decoded by the
    ffmpeg of imageio-ffmpeg."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    frames = [np.frombuffer(data, np.uint8).reshape(height, width, 3) for data in reader]
    return np.stack(frames), float(meta["fps"])


def gradient_frames(count, size=(48, 64)):
    """Smooth frames that change from one to the next (what H.264 is made for)."""
    rows, cols = np.mgrid[0:size[0], 0:size[1]]
    frames = []
    for k in range(count):
        image = np.zeros((*size, 4), np.uint8)
        image[..., 0] = (cols * 4 + 20 * k) % 256
        image[..., 1] = rows * 4
        image[..., 2] = 128
        image[..., 3] = 255
        frames.append(image)
    return frames


def test_mp4_frames_read_back_as_written(tmp_path):
    frames = gradient_frames(6)
    path = tmp_path / "anim.mp4"
    with AnimationWriter(path, fps=12) as writer:
        for image in frames:
            writer.add(image)
    movie, fps = read_mp4(path)
    assert movie.shape == (6, 48, 64, 3) and fps == 12.0
    error = np.abs(movie.astype(int) - np.stack(frames)[..., :3]).mean(axis=(1, 2, 3))
    assert error.max() < 5.0  # H.264 at CRF 17 in 4:2:0 colour: close to lossless
    # each frame is its own frame, in order
    assert np.argmin(np.abs(movie[3].astype(int) - np.stack(frames)[..., :3]).mean(
        axis=(1, 2, 3))) == 3
    assert not list(tmp_path.glob(".*partial*"))


def test_odd_sizes_are_padded_to_even():
    image = np.arange(5 * 7 * 4, dtype=np.uint8).reshape(5, 7, 4)
    even = even_frame(image)
    assert even.shape == (6, 8, 3)
    np.testing.assert_array_equal(even[:5, :7], image[..., :3])
    np.testing.assert_array_equal(even[5, :7], image[4, :, :3])
    np.testing.assert_array_equal(even[:5, 7], image[:, 6, :3])


def test_gif_loops_at_the_frame_rate(tmp_path):
    path = tmp_path / "anim.gif"
    with AnimationWriter(path, fps=4) as writer:
        for image in gradient_frames(3):
            writer.add(image)
    with Image.open(path) as gif:
        assert gif.n_frames == 3 and gif.size == (64, 48)
        assert gif.info["duration"] == 250 and gif.info["loop"] == 0


def test_an_animation_abandoned_half_way_leaves_nothing(tmp_path):
    path = tmp_path / "anim.mp4"
    path.write_bytes(b"the old file")
    with pytest.raises(RuntimeError):
        with AnimationWriter(path, fps=10) as writer:
            writer.add(gradient_frames(1)[0])
            raise RuntimeError("the renderer failed")
    assert path.read_bytes() == b"the old file"
    assert list(tmp_path.iterdir()) == [path]


def test_bad_outputs_are_refused(tmp_path):
    with pytest.raises(InputError, match=r"\.mp4 or \.gif"):
        check_output(tmp_path / "anim.avi")
    with pytest.raises(InputError, match="does not exist"):
        check_output(tmp_path / "nowhere" / "anim.mp4")
    writer = AnimationWriter(tmp_path / "a.mp4", fps=10)
    writer.add(gradient_frames(1)[0])
    with pytest.raises(ValueError, match="size"):
        writer.add(np.zeros((10, 10, 3), np.uint8))
    writer.abort()
