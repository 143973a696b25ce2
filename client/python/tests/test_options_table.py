"""The package's search keywords against the one option table
(engine/src/optimiser_table.cc), as `vopt options --json` prints it: every
row is a keyword of create_scene/update_scene/best_view's options with the
row's type, and every keyword a row."""
import json
import subprocess

from vopt import _messages

_TYPES = {"int": int, "double": float, "bool": bool}


def test_every_row_is_a_keyword_of_its_type(vopt_cli):
    table = json.loads(subprocess.check_output([vopt_cli, "options", "--json"]))["optimiser"]
    rows = {r["name"]: r for r in table}
    keys = dict(_messages._OPTIMISER_KEYS)
    for name, row in rows.items():
        if row["type"] == "choice":
            assert name in _messages._ENUMS, name
            assert sorted(_messages._ENUMS[name][1]) == sorted(row["choices"]), name
            # The wire's enum is the row's choice + 1 (0: UNSPECIFIED, unset; proto/src/convert.cc).
            numbers = {c: i + 1 for i, c in enumerate(row["choices"])}
            assert _messages._ENUMS[name][1] == numbers, name
            assert name in _messages.SCENE_KEYS, name
            continue
        assert name in keys, "row %s has no Python keyword" % name
        assert keys.pop(name) is _TYPES[row["type"]], name
    assert not keys, "keywords without a row: %s" % sorted(keys)


def test_every_steering_row_is_a_scene_keyword_of_its_type_and_default(vopt_cli):
    table = json.loads(subprocess.check_output([vopt_cli, "options", "--json"]))["steering"]
    keys = dict(_messages._STEERING_KEYS)
    for row in table:
        name = row["name"]
        assert name in keys, "steering row %s has no Python keyword" % name
        assert keys.pop(name) is _TYPES[row["type"]], name
        assert name in _messages.SCENE_KEYS, name
    assert not keys, "steering keywords without a row: %s" % sorted(keys)
    defaults = {r["name"]: r["default"] for r in table}
    assert _messages._SWITCH_MARGIN_DEFAULT == defaults["switch_margin"]
    assert _messages._MAX_TURN_DEG_DEFAULT == defaults["max_turn_deg"]
