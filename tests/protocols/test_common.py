"""Shared pieces: the evidence summary's claim region and the depth image format."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from protocols import EvidenceSummary
from protocols.geometry import decode_depth, encode_depth


def test_the_claim_region_is_an_ordered_box_and_optional() -> None:
    assert EvidenceSummary().region is None
    assert EvidenceSummary(region=(1.0, 2.0, 3.0, 4.0)).region == (1.0, 2.0, 3.0, 4.0)
    with pytest.raises(ValidationError, match="x1 <= x2"):
        EvidenceSummary(region=(5.0, 2.0, 3.0, 4.0))
    with pytest.raises(ValidationError):
        EvidenceSummary(region=(1.0, 2.0, 3.0))


def test_depth_round_trips_in_millimetres_and_keeps_no_return_apart() -> None:
    depth = np.array([[0.4567, np.nan], [0.0, 70.0]], dtype=np.float32)
    raw = encode_depth(depth)
    assert raw.dtype == np.uint16 and raw.tolist() == [[457, 0], [0, 0]]
    back = decode_depth(raw)
    assert back[0, 0] == pytest.approx(0.457) and np.isnan(back[0, 1]) and np.isnan(back[1, 1])
