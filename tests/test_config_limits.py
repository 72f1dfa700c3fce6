"""Hostile configs (issue 14, items 2-4 and 8): each gets one bounded line per cause, naming
the file and the field, its value shortened and escaped, and no traceback; sizes are limited
with the reason; a follow-on error does not repeat its cause."""

from __future__ import annotations

from pathlib import Path

from codegen.__main__ import main as codegen_main

ROOT = Path(__file__).resolve().parents[1]
PAPER = (ROOT / "configs" / "paper.toml").read_text()


def _errors(tmp_path, capsys, text: str | bytes) -> list[str]:
    path = tmp_path / "bad.toml"
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    assert codegen_main(["generate", "--config", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and not (tmp_path / "out").exists()
    assert all(ch.isprintable() for line in err.splitlines() for ch in line), err[:300]
    lines = err.strip().splitlines()
    assert lines[0].startswith(f"error: {path}: ")
    return lines


def test_an_integer_too_large_for_a_double_is_one_line(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, PAPER.replace("J = 0.2 ", "J = 1" + "0" * 400 + " "))
    assert len(lines) == 1 and len(lines[0]) < 300
    assert "plant.J = 1000" in lines[0] and "too large for a double" in lines[0]


def test_arrays_nested_thousands_deep_are_one_line(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, "x = " + "[" * 5000 + "]" * 5000 + "\n" + PAPER)
    assert lines == [f"error: {tmp_path / 'bad.toml'}: malformed TOML: arrays or inline tables"
                     " nested too deeply"]  # fmt: skip


def test_an_integer_of_5000_digits_is_one_short_line(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, PAPER.replace("J = 0.2 ", "J = " + "1" * 5000 + " "))
    assert len(lines) == 1 and len(lines[0]) < 300 and "malformed TOML" in lines[0]


def test_a_byte_that_is_not_utf8_is_named(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, PAPER.encode().replace(b"# Default", b"# \xffDefault", 1))
    assert len(lines) == 1 and "not UTF-8 text (byte 0xff at offset 2)" in lines[0]


def test_a_sigma_inv_whose_inverse_overflows_names_the_field(tmp_path, capsys):
    lines = _errors(
        tmp_path, capsys, PAPER.replace("sigma_inv = [1.7, 1.5]", "sigma_inv = [1e-310, 1.5]")
    )
    assert lines == [
        f"error: {tmp_path / 'bad.toml'}: controller.sigma_inv[0] = 1e-310: its inverse"
        " sigma = 1/1e-310 is not a finite double"
    ]


def test_a_long_string_value_is_shortened(tmp_path, capsys):
    lines = _errors(
        tmp_path, capsys, PAPER.replace('barrier = "log"', f'barrier = "{"x" * 100_000}"')
    )
    assert len(lines) == 1 and len(lines[0]) < 300 and "characters)" in lines[0]


def test_a_file_too_large_to_be_a_config_is_refused_unread(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, PAPER + "# " + "x" * 2_000_000 + "\n")
    assert len(lines) == 1 and "a config is at most 1000000 bytes" in lines[0]


def test_thousands_of_unknown_keys_are_counted_not_listed(tmp_path, capsys):
    extra = "".join(f"k{i} = 1\n" for i in range(5000))
    lines = _errors(tmp_path, capsys, extra + PAPER)
    assert len(lines) == 1 + 10 + 1 and lines[-1] == "  - the top level: 4990 more unknown fields"


def test_a_key_holding_escape_codes_cannot_forge_a_line(tmp_path, capsys):
    key = '"\\u001b[31m\\r\\n  - plant.J: fine"'
    lines = _errors(tmp_path, capsys, PAPER.replace("[plant] ", f"{key} = 1\n[plant] ", 1))
    assert len(lines) == 1 and "unknown field" in lines[0] and "\\x1b[31m\\r\\n" in lines[0]


def test_a_misspelt_field_gives_one_message_naming_the_nearest(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, PAPER.replace("sigma_inv = [", "sigma_invv = ["))
    body = "\n".join(lines)
    assert "controller.sigma_invv: unknown field" in body and "did you mean sigma_inv?" in body
    assert "missing required field" not in body  # the same cause, said once
    assert len(lines) == 1 and "nan" not in body  # no rule judged the missing value


def test_a_negative_width_is_not_also_judged_for_coverage(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, PAPER.replace("width = 0.3490658503988659", "width = -0.35"))
    assert len(lines) == 1 and "rbf.s1.width = -0.35: must lie in [1e-18, 1e18]" in lines[0]


def test_coverage_lists_every_gap(tmp_path, capsys):
    text = PAPER.replace(
        "centres = [-0.6981317007977318, -0.3490658503988659, 0.0, 0.3490658503988659,"
        " 0.6981317007977318]",
        "centres = [-0.6, -0.3, 0.0, 0.3, 0.6]",
    ).replace("width = 0.3490658503988659", "width = 0.05")
    (line,) = _errors(tmp_path, capsys, text)
    # six gaps over +-0.698: [-0.698, -0.65], [-0.55, -0.35], ... [0.65, 0.698]; five shown
    assert "rbf.s1.centres: nodes o +- width (width = 0.05) leave x2 in [-0.698132, -0.65]," in line
    assert line.count("], [") == 4 and "[0.35, 0.55] and 1 more uncovered" in line, line


def test_a_network_of_too_many_nodes_is_refused_with_the_reason(tmp_path, capsys):
    nodes = ", ".join("0.0" for _ in range(2000))
    text = PAPER.replace(
        "centres = [-0.6981317007977318, -0.3490658503988659, 0.0, 0.3490658503988659,"
        " 0.6981317007977318]",
        f"centres = [{nodes}]",
    )
    lines = _errors(tmp_path, capsys, text)
    assert any("rbf.s1.centres: 2000 nodes; at most 1000 per network" in line for line in lines)


def test_init_refusing_a_default_names_the_file_and_the_config_field(tmp_path, capsys):
    """c3 = 1e39 is finite in double but not in float: the float build's init would refuse it."""
    lines = _errors(
        tmp_path, capsys, PAPER.replace("c = [226.0, 215.0, 256.0]", "c = [226.0, 215.0, 1e39]")
    )
    assert len(lines) == 1, lines
    assert "the float build's init would reject" in lines[0]
    assert "c3 = c[2] = inf (from controller.c[2] = 1e+39)" in lines[0]


def test_rates_too_large_for_the_margin_name_the_cause(tmp_path, capsys):
    """sigma_inv = 1e308 makes every rate overflow: the barrier margin has no points, and the
    message says it was the non-finite outputs, not kc, and which fields set them."""
    lines = _errors(tmp_path, capsys, PAPER.replace("sigma_inv = [1.7,", "sigma_inv = [1e308,"))
    assert len(lines) == 1, lines
    assert "rounding margin needs at least 1000 seeded points" in lines[0]
    assert "80000 gave a non-finite output" in lines[0] and "sigma_inv" in lines[0]


def test_a_literal_the_float_type_cannot_hold_names_the_file(tmp_path, capsys):
    lines = _errors(tmp_path, capsys, PAPER.replace("u_max = 10.0", "u_max = 1e308"))
    assert len(lines) == 1 and "controller.u_max = 1e+308" in lines[0], lines
