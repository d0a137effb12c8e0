"""The bundled products with shapes: inference gives their hand-written unions (SPEC §6)."""

from pathlib import Path

import pytest

from disasm_gui.core.geometry import inference
from disasm_gui.core.loading import load_product

ROOT = Path(__file__).resolve().parents[1]
WITH_SHAPES = ["gear_pump.yaml", "desktop_pc.yaml"]


@pytest.mark.parametrize("name", WITH_SHAPES)
def test_inference_reproduces_the_bundled_unions(name):
    product = load_product(ROOT / "products" / name)
    assert all(c.shape is not None for c in product.components)
    assert all(f.shape is not None for f in product.fasteners)
    r = inference.infer(product)
    assert r.overlaps == []
    diff = inference.differences(product, r)
    assert {k: v for k, v in diff.items() if v} == {}
    # and the other way round, every union of the file is inferred (not merely not contradicted)
    inferred = {inference.union_key(u) for u in r.unions()}
    assert {inference.union_key(u) for u in product.unions} == inferred
    for f in product.fasteners:
        assert set(r.fastens[f.id]) == set(f.fastens)  # (inference lists them in file order)
