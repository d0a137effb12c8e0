"""The JSON Schema of the product format accepts the bundled products and what we save."""

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from disasm_gui.core.product.productfile import dump_product_text
from disasm_gui.core.loading import load_product

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = json.loads((ROOT / "resources" / "schemas" / "product.schema.json").read_text())


@pytest.mark.parametrize("path", sorted((ROOT / "products").glob("*.yaml")), ids=lambda p: p.name)
def test_bundled_and_saved_products_pass_the_schema(path):
    jsonschema.validate(yaml.safe_load(path.read_text()), SCHEMA)
    jsonschema.validate(yaml.safe_load(dump_product_text(load_product(path))), SCHEMA)


def test_schema_rejects_unknown_keys_and_bad_costs():
    doc = yaml.safe_load((ROOT / "products" / "minimal.yaml").read_text())
    doc["unions"][0]["costs"]["gripper"] = 0
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, SCHEMA)
    doc = yaml.safe_load((ROOT / "products" / "minimal.yaml").read_text())
    doc["colour"] = "red"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, SCHEMA)
