"""The pixel-embedder network: shapes, unit features, and a text space that keeps cosines."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lovmm.mapping.text import encode_texts
from lovmm.perception.model import IN_CHANNELS, PixelEmbedderNet, text_basis


def test_forward_gives_unit_features_at_a_quarter_resolution():
    net = PixelEmbedderNet(8, (4, 8, 8, 8)).eval()
    with torch.no_grad():
        out = net(torch.randn(2, IN_CHANNELS, 60, 80))
    assert out.shape == (2, 8, 15, 20)
    torch.testing.assert_close(out.norm(dim=1), torch.ones(2, 15, 20))
    with pytest.raises(ValueError, match="four positive"):
        PixelEmbedderNet(8, (4, 8))


def test_the_text_basis_keeps_cosines_of_vocabulary_embeddings():
    names = ["sofa", "bed", "table", "rug", "other"]
    e = encode_texts(names)
    basis = text_basis(e)
    assert basis.shape == (e.shape[1], len(names))
    np.testing.assert_allclose(basis.T @ basis, np.eye(len(names)), atol=1e-5)
    proj = e @ basis
    np.testing.assert_allclose(proj @ proj.T, e @ e.T, atol=1e-5)  # features in the span score texts exactly
    couch = encode_texts(["couch"])[0] @ basis
    assert np.linalg.norm(couch) < 1.0 and int(np.argmax(proj @ couch)) == 0
