"""The camera encoder's keypoint token (vision.SpatialSoftmax): it reads where a feature is."""

from __future__ import annotations

import torch

from pipeline.policies.dexvla.vision import CameraEncoder, SpatialSoftmax


def test_a_keypoint_is_the_expected_position_of_its_feature():
    head = SpatialSoftmax(channels=2, keypoints=1, dim=8)
    with torch.no_grad():
        head.score.weight.zero_()
        head.score.weight[0, 1] = 50.0  # the keypoint scores channel 1 only, sharply
        head.score.bias.zero_()
    maps = torch.zeros(2, 2, 6, 8)
    maps[0, 1, 0, 7] = 1.0  # top right
    maps[1, 1, 3, 2] = 0.5  # between rows 2 and 3 of 6: a weaker peak, and a second one below it
    maps[1, 1, 4, 2] = 0.5
    xy = head.expected_xy(maps)
    torch.testing.assert_close(xy[0, 0], torch.tensor([1.0, -1.0]), atol=1e-3, rtol=0)
    want_y = (-1 + 2 * 3 / 5 + -1 + 2 * 4 / 5) / 2  # halfway between the two rows' centres: finer than a cell
    torch.testing.assert_close(xy[1, 0], torch.tensor([-1 + 2 * 2 / 7, want_y]), atol=1e-3, rtol=0)


def test_the_keypoints_move_with_an_object_inside_one_pooling_cell():
    torch.manual_seed(0)
    enc = CameraEncoder([8, 8, 8], [2, 3], dim=16, keypoints=4)
    assert enc.n_tokens == 7
    images = torch.full((2, 3, 96, 128), 0.2)
    images[0, :, 10:26, 10:26] = 1.0  # a bright square, the same pooling cell, a few pixels apart
    images[1, :, 10:26, 14:30] = 1.0
    with torch.no_grad():
        maps = enc.backbone(images * 2 - 1)
        xy = enc.keypoints.expected_xy(maps)
        tokens = enc(images)
    assert tokens.shape == (2, 7, 16)
    assert not torch.allclose(xy[0], xy[1], atol=1e-4)  # the keypoints moved with the square
    assert CameraEncoder([8, 8, 8], [2, 3], dim=16).n_tokens == 6  # none by default: existing checkpoints unchanged
