"""Hostile files: FMU (and SSP) archives crafted to write outside the extraction folder, oversized or truncated
archives, XML entity expansion, and scenario files that try to write outside the output folder or to call an
arbitrary function. Each is refused with a clear message by the master (``ehsm run``: load, extraction) and by
the validator (``ehsm validate``), and nothing is written outside the work folder: the tests look there.
"""
from __future__ import annotations

import io
import stat
import textwrap
import uuid
import warnings
import zipfile
from pathlib import Path

import pytest

from ehsm.slaves.archive import ArchiveError, check_archive, extract_archive, parse_xml
from ehsm.commands.cli import main
from ehsm.slaves.slave import extract_cached, read_model_info

TAG = f"ehsm_escape_{uuid.uuid4().hex[:8]}"
ESCAPES = [Path("/tmp") / f"{TAG}_abs.txt", Path("/tmp") / f"{TAG}_link"]

BILLION_LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE m [\n<!ENTITY l0 "lol">\n'
                  + "".join(f'<!ENTITY l{i} "{("&l%d;" % (i - 1)) * 10}">\n' for i in range(1, 10))
                  + ']>\n<fmiModelDescription fmiVersion="2.0" modelName="&l9;" guid="{x}">'
                  '<CoSimulation modelIdentifier="m"/><ModelVariables/><ModelStructure/></fmiModelDescription>\n')
XXE = ('<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n'
       '<fmiModelDescription fmiVersion="2.0" modelName="&e;" guid="{x}"><CoSimulation modelIdentifier="m"/>'
       '<ModelVariables/><ModelStructure/></fmiModelDescription>\n')


def _copy_members(src: Path, zout: zipfile.ZipFile, skip=()) -> None:
    with zipfile.ZipFile(src) as zin:
        for info in zin.infolist():
            if info.filename not in skip:
                zout.writestr(info, zin.read(info))


def hostile_fmus(base: Path, good: Path, depth: int) -> dict[str, tuple[Path, str]]:
    """name -> (archive, words the refusal must contain). Each is a real FMU plus one hostile change."""
    up = "../" * depth
    out = {}

    def make(name, words, extra=None, skip=(), raw=None):
        path = base / f"{name}.fmu"
        if raw is not None:
            path.write_bytes(raw)
        else:
            with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
                _copy_members(good, z, skip)
                if extra:
                    extra(z)
        out[name] = (path, words)

    make("dotdot", "contains '..'", lambda z: z.writestr(f"resources/{up}{TAG}_dotdot.txt", "escaped"))
    make("absolute", "absolute path", lambda z: z.writestr(str(ESCAPES[0]), "escaped"))

    def link(z):
        info = zipfile.ZipInfo("resources/link")
        info.create_system = 3
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        z.writestr(info, str(ESCAPES[1]))
    make("symlink", "symbolic link", link)
    make("backslash", "backslash", lambda z: z.writestr("resources\\..\\..\\x.txt", "escaped"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # zipfile warns about the duplicate it writes
        make("duplicate", "appears twice", lambda z: z.writestr("modelDescription.xml", "<x/>"))
    make("zip_bomb", "zip bomb", lambda z: z.writestr("resources/zeros.bin", b"\0" * (20 * 2 ** 20)))
    data = good.read_bytes()
    make("truncated", "truncated or corrupt", raw=data[: len(data) // 2])
    make("not_a_zip", "not a readable zip archive", raw=b"MZ" + bytes(1000))
    make("no_description", "modelDescription.xml is missing", skip=("modelDescription.xml",))
    guid = read_model_info(good).guid
    make("billion_laughs", "declares a DTD",
         lambda z: z.writestr("modelDescription.xml", BILLION_LAUGHS.replace("{x}", guid)),
         skip=("modelDescription.xml",))
    make("external_entity", "declares a DTD",
         lambda z: z.writestr("modelDescription.xml", XXE.replace("{x}", guid)), skip=("modelDescription.xml",))
    return out


@pytest.fixture(scope="module")
def zoo(tmp_path_factory, fmus):
    base = tmp_path_factory.mktemp("hostile")
    depth = len(base.parts) + 2  # enough '..' to reach the file system root from any extraction folder
    return hostile_fmus(base, fmus["PID"], depth)


def outside_untouched(*roots: Path) -> None:
    """No escaped file anywhere we can think of: the absolute targets, the root, the temp folder, the roots."""
    for p in ESCAPES:
        assert not p.exists() and not p.is_symlink(), p
    for folder in {Path("/"), Path("/tmp"), *roots, *[r.parent for r in roots]}:
        assert not list(folder.glob(f"{TAG}*")), folder


CASES = ["dotdot", "absolute", "symlink", "backslash", "duplicate", "zip_bomb", "truncated", "not_a_zip",
         "no_description", "billion_laughs", "external_entity"]


@pytest.mark.parametrize("case", CASES)
def test_master_refuses_hostile_fmu(zoo, case, tmp_path, fmu_cache, capsys):
    path, words = zoo[case]
    scen = tmp_path / "s.toml"
    scen.write_text(textwrap.dedent(f"""
        [experiment]
        stop = 0.01
        step = 0.001
        [components.x]
        fmu = "{path}"
    """))
    out = tmp_path / "out"
    code = main(["run", str(scen), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and words in err, err
    assert "components.x.fmu" in err
    with pytest.raises(ArchiveError, match=words.replace("(", r"\(").replace(")", r"\)")):
        extract_cached(path)
    assert not out.exists()
    assert not fmu_cache.exists() or not any(fmu_cache.iterdir()), list(fmu_cache.iterdir())
    outside_untouched(tmp_path, path.parent, fmu_cache)


@pytest.mark.parametrize("case", CASES)
def test_validator_refuses_hostile_fmu(zoo, case, tmp_path, capsys):
    path, words = zoo[case]
    code = main(["validate", "--static-only", str(path)])
    text = capsys.readouterr().out
    assert code == 1 and words.split()[0] in text, text
    outside_untouched(tmp_path, path.parent)


def test_oversized_archive_is_refused_and_the_limit_can_be_raised(fmus, tmp_path, monkeypatch, fmu_cache):
    """A real FMU (about 840 kB uncompressed) against a 256 kB limit set with EHSM_MAX_FMU_BYTES, then the
    default limit (1 GiB)."""
    monkeypatch.setenv("EHSM_MAX_FMU_BYTES", str(2 ** 18))
    with pytest.raises(ArchiveError, match="more than the limit of 262144.*EHSM_MAX_FMU_BYTES"):
        extract_cached(fmus["PID"])
    assert not any(fmu_cache.glob("*")) if fmu_cache.exists() else True
    monkeypatch.delenv("EHSM_MAX_FMU_BYTES")
    assert (extract_cached(fmus["PID"]) / "modelDescription.xml").is_file()
    assert [p.name for p in fmu_cache.iterdir()] == [read_model_info(fmus["PID"]).sha256]


def test_member_lying_about_its_size_is_stopped(tmp_path):
    """Declared sizes are what the checks read; the decompressor stops at the declared size and the CRC check
    fails, so a member that lies cannot write more than it declared."""
    path = tmp_path / "liar.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        z.writestr("resources/big.bin", b"\1" * 100_000)
    raw = bytearray(path.read_bytes())
    # patch the central-directory entry of big.bin: declared uncompressed size 1000 instead of 100000
    cd = raw.rfind(b"PK\x01\x02")
    raw[cd + 24:cd + 28] = (1000).to_bytes(4, "little")
    lh = raw.find(b"PK\x03\x04", raw.find(b"resources/big.bin") - 40)
    raw[lh + 22:lh + 26] = (1000).to_bytes(4, "little")
    path.write_bytes(bytes(raw))
    dest = tmp_path / "x"
    with pytest.raises(ArchiveError, match="damaged"):
        extract_archive(path, dest)
    big = dest / "resources" / "big.bin"
    assert not big.exists() or big.stat().st_size <= 1000


def test_ssp_archive_gets_the_same_checks(tmp_path):
    """The archive checks the SSP reader uses (ehsm/ssp/read.py) on an SSP file: SystemStructure.ssd at the root;
    the SSP-specific hostile packages are in tests/ssp/test_ssp_hostile.py."""
    path = tmp_path / "sys.ssp"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", "<ssd:SystemStructureDescription/>")
        z.writestr(f"resources/../../{TAG}_ssp.txt", "escaped")
    with pytest.raises(ArchiveError, match="contains '..'"):
        extract_archive(path, tmp_path / "x", required="SystemStructure.ssd")
    outside_untouched(tmp_path)


def test_xml_parser_refuses_dtds_and_expands_nothing():
    with pytest.raises(ArchiveError, match="declares a DTD"):
        parse_xml(BILLION_LAUGHS.encode(), "md")
    with pytest.raises(ArchiveError, match="declares a DTD"):
        parse_xml(XXE.encode(), "md")
    with pytest.raises(ArchiveError, match="not well-formed"):
        parse_xml(b"<a><b></a>", "md")
    assert parse_xml(b'<?xml version="1.0"?><a x="1"/>', "md").getroot().get("x") == "1"


def test_check_archive_accepts_the_real_fmus(fmus):
    for path in fmus.values():
        names = [i.filename for i in check_archive(path)]
        assert "modelDescription.xml" in names


@pytest.mark.parametrize("file", ["../escape.png", "/tmp/ehsm_escape_abs.png", "sub/plot.png", "..", ""])
def test_scenario_plot_file_cannot_leave_the_output_folder(tmp_path, capsys, file):
    scen = tmp_path / "s.toml"
    scen.write_text(textwrap.dedent(f"""
        [experiment]
        stop = 0.1
        step = 0.01
        [components.a]
        model = "ehsm.slaves.mock:linear"
        options = {{ A = [[0.0]], B = [[1.0]], C = [[1.0]], x0 = [1.0], inputs = ["u"], outputs = ["y"] }}
        [[plots]]
        variables = ["a.y"]
        file = "{file}"
    """))
    out = tmp_path / "deep" / "out"
    code = main(["run", str(scen), "--out", str(out), "--plot"])
    err = capsys.readouterr().err
    assert code == 2 and "plots[0].file" in err and "inside the output folder" in err
    assert not out.exists() and not (tmp_path / "deep" / "escape.png").exists()
    assert not Path("/tmp/ehsm_escape_abs.png").exists()


def test_scenario_cannot_call_an_arbitrary_function(tmp_path, capsys):
    """``model = "os:system"`` with a component named like a shell command would run it at load time; only
    slave factories are accepted."""
    marker = tmp_path / f"{TAG}_pwned"
    scen = tmp_path / "s.toml"
    scen.write_text(textwrap.dedent(f"""
        [experiment]
        stop = 0.1
        step = 0.01
        [components."touch {marker}"]
        model = "os:system"
    """))
    code = main(["run", str(scen), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "is not a slave factory" in err
    assert not marker.exists()
    code = main(["validate", str(scen)])
    assert not marker.exists()


def test_scenario_file_that_is_not_toml_or_huge_is_refused(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_bytes(b"\xff\xfe" + bytes(range(256)) * 100)
    assert main(["run", str(scen), "--out", str(tmp_path / "o")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    scen.write_text("[experiment]\nstop = 1e400\nstep = 0.0\n" + "x = 1\n" * 10)
    assert main(["run", str(scen), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_zip_written_in_memory_with_links_is_caught_by_the_member_check():
    """The Unix mode bits are the only sign of a link in a zip: check the rule on its own."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("modelDescription.xml", "<x/>")
        info = zipfile.ZipInfo("fifo")
        info.create_system = 3
        info.external_attr = (stat.S_IFIFO | 0o644) << 16
        z.writestr(info, "")
    buf.seek(0)
    with pytest.raises(ArchiveError, match="special file"):
        check_archive(buf)
