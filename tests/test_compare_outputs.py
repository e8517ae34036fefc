"""The output-tree comparison used to check that a refactor keeps every number."""

import json

from compare_outputs import compare


def _tree(root, w, note="x", t=1.0):
    root.mkdir()
    (root / "w.csv").write_text(f"gamma,w,wall_s\n0.1,{w},{t}\n0.2,2.0,{t}\n")
    (root / "sub").mkdir()
    (root / "sub" / "summary.json").write_text(json.dumps(
        {"w_s": w, "note": note, "total_wall_s": t, "missing": float("nan")}))
    return root


def test_equal_trees_and_run_times_give_no_difference(tmp_path):
    a = _tree(tmp_path / "a", 3.0, t=1.0)
    b = _tree(tmp_path / "b", 3.0 * (1 + 1e-12), t=9.0)
    assert compare(a, b) == []


def test_a_changed_number_text_or_file_is_reported(tmp_path):
    a = _tree(tmp_path / "a", 3.0)
    b = _tree(tmp_path / "b", 3.1, note="y")
    diffs = compare(a, b)
    assert any(d.startswith("w.csv: w") for d in diffs)
    assert any("summary.json: .w_s: 3.0 vs 3.1" in d for d in diffs)
    assert any(".note" in d for d in diffs)
    (b / "w.csv").unlink()
    assert any("w.csv: missing" in d for d in compare(a, b))
