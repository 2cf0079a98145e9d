"""The examples of docs/*.md and README.md run, and print what the pages show.

Python examples: a page shows a block's output in a ```text block right after it (only blank
lines between).  Every block is run in order in one namespace per page; a block that prints
must show its output, and the shown output must be the printed one: the same text around the
numbers (whitespace aside), and each shown number the printed one to the digits it shows
(within half a unit of its last digit, so a page may round).

README.md's examples are shell commands and a TOML file: every ``gsc-harmonic`` command line
must parse with the CLI and its ``--set`` overrides apply to the default configuration, the
TOML example must load, and the numbers with which it describes the default run must be the
default configuration's and the reference pattern's, to the digits shown.
"""
import re
import shlex
from pathlib import Path

import pytest

from gsc_harmonic.beams.reference import ReferencePattern
from gsc_harmonic.beams.reference_response import reference_properties
from gsc_harmonic.cli import _parser
from gsc_harmonic.config import RunConfig, apply_overrides, load_config

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"
BLOCK = re.compile(r"```python\n(.*?)```(?:[ \t]*\n(?:[ \t]*\n)*```text\n(.*?)```)?", re.DOTALL)
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _pages():
    return sorted(p for p in [*DOCS.glob("*.md"), README] if BLOCK.search(p.read_text()))


def _digits_agree(shown: str, value: float) -> bool:
    """Whether ``value`` rounds to ``shown`` at the digits ``shown`` has (half a unit of its last digit)."""
    mantissa, _, exponent = shown.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    unit = 10.0 ** (int(exponent or 0) - decimals)
    return abs(value - float(shown)) <= 0.5 * unit * (1 + 1e-9) + 1e-12 * abs(value)


def _assert_output_agrees(shown: str, printed: str, where: str) -> None:
    skeleton = [" ".join(NUMBER.sub("#", t).split()) for t in (shown, printed)]
    assert skeleton[0] == skeleton[1], f"{where}: the page shows\n{shown}\nbut the block prints\n{printed}"
    for s, p in zip(NUMBER.findall(shown), NUMBER.findall(printed)):
        assert _digits_agree(s, float(p)), f"{where}: the page shows {s}, the block prints {p}"


def test_digit_comparison():
    # rounding to the digits shown passes, one unit off in the last digit fails
    assert _digits_agree("0.98382", 0.9838170951216616) and not _digits_agree("0.98383", 0.9838170951216616)
    assert _digits_agree("13.76", 13.755978) and not _digits_agree("13.75", 13.755978)
    assert _digits_agree("2", 2.029) and not _digits_agree("3", 2.029)
    assert _digits_agree("1.5e-05", 1.46e-5) and not _digits_agree("1.4e-05", 1.46e-5)
    with pytest.raises(AssertionError, match="shows 9601"):
        _assert_output_agrees("ring_set 9600 9601", "ring_set 9600 960", "x")
    with pytest.raises(AssertionError, match="but the block prints"):
        _assert_output_agrees("GSC peak: 13.76", "GSC peak [uK]: 13.755978", "x")


@pytest.mark.parametrize("page", _pages(), ids=lambda p: p.name)
def test_doc_examples_print_what_the_page_shows(page, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, (block, shown) in enumerate(BLOCK.findall(page.read_text())):
        where = f"{page.name} block {i}"
        try:
            exec(compile(block, where, "exec"), namespace)  # noqa: S102 - running the example is the test
        except Exception as exc:  # pragma: no cover - the failure message is the point
            raise AssertionError(f"{where} failed: {exc!r}\n{block}") from exc
        printed = capsys.readouterr().out
        if printed.strip() and not shown.strip():
            raise AssertionError(f"{where} prints but the page shows no ```text output after it:\n{printed}")
        _assert_output_agrees(shown, printed, where)


def test_api_page_has_examples():
    assert any(p.name == "api.md" for p in _pages())


def _readme_blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), re.DOTALL)


def test_readme_commands_parse_and_their_overrides_apply():
    lines = [line.split(" # ")[0].strip() for b in _readme_blocks("bash") for line in b.splitlines()]
    commands = []
    for line in lines:
        for part in line.split("&&"):
            words = shlex.split(part)
            if "gsc-harmonic" in words:
                commands.append(words[words.index("gsc-harmonic") + 1:])  # after a launcher (mpirun -n 2)
    assert len(commands) >= 7, commands
    for argv in commands:
        try:
            args = _parser().parse_args(argv)
        except SystemExit as exc:  # argparse's usage error
            raise AssertionError(f"README: 'gsc-harmonic {shlex.join(argv)}' does not parse") from exc
        apply_overrides(RunConfig(), getattr(args, "overrides", []) or [])


def test_readme_toml_example_loads(tmp_path):
    (toml,) = _readme_blocks("toml")
    path = tmp_path / "my-run.toml"
    path.write_text(toml)
    cfg = load_config(path)
    assert cfg.beam.main == str(tmp_path / "patterns" / "main.grd")  # paths relative to the file
    assert cfg.sky.coord == "E"


def test_readme_numbers_are_the_default_run():
    text = " ".join(README.read_text().split())
    cfg = RunConfig()
    scan = re.search(r"stepped (\S+)° every (\S+) days \((\d+) rings\), (\d+) samples per circle, α = (\S+)°, "
                     r"beam at θ_B = (\S+)°, φ_B = (\S+)°", text)
    assert scan, "README no longer describes the default scan as this test reads it"
    s = cfg.scan
    for shown, value in zip(scan.groups(), (360.0 / s.n_spin, s.mission_days / s.n_spin, s.n_spin, s.n_samples,
                                            s.alpha_deg, s.theta_b_deg, s.phi_b_deg)):
        assert _digits_agree(shown, value), (shown, value)
    pat = re.search(r"pattern \((\S+) dBi, (\S+)′ FWHM, (\S+) % of ∫J in (\S+)°–(\S+)°, (\S+) % beyond (\S+)°\) "
                    r"split at (\S+)° and (\S+)°", text)
    assert pat, "README no longer describes the reference pattern as this test reads it"
    props = reference_properties(ReferencePattern())
    lo, hi = cfg.beam.edges_deg
    for shown, value in zip(pat.groups(), (props["directivity_dbi"], props["fwhm_arcmin"],
                                           100 * props["fraction_1p2_5"], lo, hi, 100 * props["fraction_ge_5"], hi,
                                           lo, hi)):
        assert _digits_agree(shown, value), (shown, value)
    nside = re.search(r"RING, nside (\d+)\)", text)
    assert nside and int(nside.group(1)) == cfg.output.nside
