"""The report's control section: frequency responses with resonances and the design."""

import pytest

pytest.importorskip("control")


def test_control_section_writes_figure_table_and_design(tmp_path):
    from wheelset_model.report.document import control_section

    md = control_section(tmp_path, quick=True, fmu=False)
    text = "\n".join(md)
    assert (tmp_path / "frequency_responses.png").stat().st_size > 1000
    rows = [line for line in text.splitlines() if line.startswith("| 0.")]
    assert len(rows) == 6  # 3 slips × 2 speeds
    # on the falling branch (s0 = 0.014) the slip pole is unstable: positive real part
    assert all(float(r.split("|")[-2]) > 0 for r in rows if r.startswith("| 0.014"))
    assert "requirements met on the whole grid: True" in text
    # the design's time beside the machine's eigh, so a reader can scale it (issue contract)
    line = next(x for x in md if x.startswith("Design time "))
    seconds, eigh = float(line.split()[2]), float(line.split("(")[-1].split()[0])
    assert 0 < eigh < 1e3 * seconds and "× one bare eigh" in line


def test_drive_slave_found_in_the_tree_or_the_working_folder(tmp_path, monkeypatch):
    """The report's co-simulation finds the controller slave beside the package (source tree)
    and, for an installed package, in the folder the report runs in."""
    import wheelset_model.report.document as doc

    tree = doc.drive_slave(tmp_path)
    assert tree is not None and tree.name == "antislip_drive.py" and tree.is_file()
    installed = tmp_path / "site" / "wheelset_model" / "report" / "document.py"
    monkeypatch.setattr(doc, "__file__", str(installed))
    assert doc.drive_slave(tmp_path) is None  # neither beside the package nor in tmp_path
    clone = tmp_path / "clone"
    (clone / "examples" / "antislip_drive").mkdir(parents=True)
    (clone / "examples" / "antislip_drive" / "antislip_drive.py").write_text("# slave\n")
    assert doc.drive_slave(clone) == clone / "examples" / "antislip_drive" / "antislip_drive.py"
