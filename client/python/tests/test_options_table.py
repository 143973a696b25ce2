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
            assert name in _messages.SCENE_KEYS, name
            continue
        assert name in keys, "row %s has no Python keyword" % name
        assert keys.pop(name) is _TYPES[row["type"]], name
    assert not keys, "keywords without a row: %s" % sorted(keys)
