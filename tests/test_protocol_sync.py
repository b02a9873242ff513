"""The page's TypeScript message types are generated from the protocol's one definition."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import jsonschema
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "envpaint" / "server" / "protocol.schema.json"
GENERATED = ROOT / "web" / "src" / "protocol.gen.ts"


def test_the_schema_is_a_valid_json_schema():
    jsonschema.Draft202012Validator.check_schema(json.loads(SCHEMA.read_text()))


def test_generated_typescript_is_up_to_date():
    """The generator's check mode; ./run test also runs it before the build, which only checks."""
    if not (ROOT / "web" / "node_modules").exists() or not shutil.which("node"):
        reason = "web/node_modules not installed (./run test installs it)"
        if os.environ.get("ENVPAINT_REQUIRE_E2E"):  # set by ./run test
            pytest.fail(reason)
        pytest.skip(reason)
    result = subprocess.run(["node", "scripts/gen-protocol.mjs", "--check"], cwd=ROOT / "web",
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_every_message_type_appears_in_the_generated_types():
    schema = json.loads(SCHEMA.read_text())
    text = GENERATED.read_text()
    for name in ("ClientMessage", "ServerMessage"):
        for ref in schema["$defs"][name]["oneOf"]:
            definition = ref["$ref"].rsplit("/", 1)[1]
            kind = schema["$defs"][definition]["properties"]["type"]["const"]
            assert f"export interface {definition} " in text
            assert f'type: "{kind}";' in text
