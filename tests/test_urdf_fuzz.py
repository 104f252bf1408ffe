"""Fuzzing the URDF reader (issue 33): numbers, lists, nesting, encodings, DTDs and entities.

The file is ``test_urdf.ARM`` with one thing varied.  Whatever the variation, reading ends in a
robot or in one RobotFileError of one line, nothing else; a robot is the file's robot and not another
(every joint read, each number its decimal's value); a number is accepted exactly when it is a decimal
in ASCII digits (checked against Python's own float on the characters of such a decimal, a grammar
written apart from eectl's); a DTD is never let through, whatever the encoding.  The last test runs
``eectl analyze`` as a process on files with characters inserted, with the assertions of
tests/test_fuzz.py (exit 0, 1 or 2, one error line, no traceback, nothing written on 2, bounded time
and memory).  Examples are derandomized, so that CI runs the same ones every time.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_fuzz import assert_clean_ending, run_eectl
from test_urdf import ARM, four_joints_behind

from eectl.errors import RobotFileError
from eectl.model.robot import load_robot
from eectl.model.urdf import MAX_DEPTH

FUZZ = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
L2_MASS = '<link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>'
J3_ORIGIN = '<origin xyz="1 0 0" rpy="0 0 0"/>'
DECIMAL_CHARACTERS = set("0123456789+-.eE")
XML_SPACE = " \t\r\n"


def read(tmp_path, text: str | bytes):
    """The robot of a URDF text, or the RobotFileError it is refused with (of one line)."""
    path = tmp_path / "arm.urdf"
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    try:
        return load_robot(path)
    except RobotFileError as error:
        assert len(str(error).splitlines()) == 1, str(error)
        return error


def decimal(text: str) -> float | None:
    """The value of ``text`` if it is one decimal in ASCII digits (XML white space around it), else None."""
    text = text.strip(XML_SPACE)
    if not text or not set(text) <= DECIMAL_CHARACTERS:
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


numbers = st.one_of(
    st.from_regex(r"[+-]?([0-9]{1,4}(\.[0-9]{0,3})?|\.[0-9]{1,3})([eE][+-]?[0-9]{1,3})?", fullmatch=True),
    st.floats().map(repr),
    st.text("0123456789+-.eE_ \t\n\u00a0１٣\u2003", max_size=10),
    st.sampled_from(["1_0", "１", "٣", "0x1", "inf", "NaN", "1e999", "1,5", "½", "1 2", "", " 1 ", "+.5e-0"]),
    st.text(max_size=6),
)


@FUZZ
@given(value=numbers)
def test_a_mass_is_its_decimal_or_refused(tmp_path_factory, value):
    robot = read(tmp_path_factory.mktemp("fuzz"), ARM.replace(L2_MASS, L2_MASS.replace('"1"', quoteattr(value)), 1))
    expected = decimal(value)
    if expected is None or not 1e-6 <= expected <= 1e6:  # the robot format's masses
        assert isinstance(robot, RobotFileError), (value, robot)
    else:
        assert not isinstance(robot, RobotFileError), (value, str(robot))
        assert [float(j.link.mass) for j in robot.joints] == [1.0, expected, 1.0]


SEPARATORS = [" ", "\t", "\n", "  ", "\r\n", "\u00a0", "\u2003", ",", ""]


@FUZZ
@given(
    tokens=st.lists(st.sampled_from(["0", "1", "0.5", "-0", ".0", "1_0", "１", "nan", "2e0"]), max_size=5),
    separators=st.lists(st.sampled_from(SEPARATORS), min_size=5, max_size=5),
)
def test_an_origin_is_three_decimals_apart_by_xml_white_space_or_refused(tmp_path_factory, tokens, separators):
    xyz = "".join(token + separator for token, separator in zip(tokens, separators)).rstrip(XML_SPACE)
    robot = read(tmp_path_factory.mktemp("fuzz"), ARM.replace(J3_ORIGIN, f"<origin xyz={quoteattr(xyz)}/>", 1))
    parts = xyz.strip(XML_SPACE).replace("\t", " ").replace("\r", " ").replace("\n", " ").split(" ")
    values = [decimal(part) for part in parts if part]
    if len(values) == 3 and None not in values and values[1:] == [0, 0]:
        assert not isinstance(robot, RobotFileError), (xyz, str(robot))
        assert float(robot.joints[2].link.length) == values[0]
    else:
        assert isinstance(robot, RobotFileError), (xyz, robot.joints[2].link.length)


@FUZZ
@given(depth=st.integers(3, 3 * MAX_DEPTH))
def test_every_joint_is_read_or_the_file_is_refused_at_any_nesting(tmp_path_factory, depth):
    robot = read(tmp_path_factory.mktemp("fuzz"), four_joints_behind(depth))
    if depth <= MAX_DEPTH:
        assert robot.coordinates == ("j1", "j2", "j3", "j4")
    else:
        assert isinstance(robot, RobotFileError) and f"nested deeper than {MAX_DEPTH}" in str(robot)


ENCODINGS = ["utf-8", "utf-8-sig", "utf-16", "utf-16-le", "utf-16-be", "latin-1", "cp1252", "ascii", "utf-32"]
DTDS = [
    "<!DOCTYPE robot>",
    '<!DOCTYPE robot [<!ENTITY m "7">]>',
    '<!DOCTYPE robot [<!ENTITY m SYSTEM "file:///etc/hostname">]>',
    '<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/robot.dtd">',
    '<!DOCTYPE robot [<!ENTITY % p "x"> <!ENTITY m "%p;">]>',
    '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY m "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>',
]


@FUZZ
@given(
    encoding=st.sampled_from(ENCODINGS),
    declared=st.one_of(st.none(), st.sampled_from([*ENCODINGS, "UTF-16", "ISO-8859-1", "shift_jis", "nope"])),
    dtd=st.one_of(st.none(), st.sampled_from(DTDS)),
)
def test_a_dtd_never_passes_and_the_file_is_read_whole_or_refused_in_any_encoding(
    tmp_path_factory, encoding, declared, dtd
):
    head = '<?xml version="1.0"?>' if declared is None else f'<?xml version="1.0" encoding="{declared}"?>'
    body = ARM.split("?>", 1)[1]
    plain = read(tmp_path_factory.mktemp("fuzz"), (head + body).encode(encoding))
    if isinstance(plain, RobotFileError):
        assert plain.key == "", str(plain)  # refused as XML: an encoding declared otherwise than written
    else:
        assert plain.coordinates == ("j1", "j2", "j3")
        assert [float(j.link.mass) for j in plain.joints] == [1.0, 1.0, 1.0]
    if dtd is not None:  # the entity, where one is declared, is the mass of l2
        body = body.replace(L2_MASS, L2_MASS.replace('"1"', '"&m;"'), 1) if "ENTITY m" in dtd else body
        robot = read(tmp_path_factory.mktemp("fuzz"), (head + dtd + body).encode(encoding))
        assert isinstance(robot, RobotFileError)
        if not isinstance(plain, RobotFileError):  # expat decodes this file: it meets the DTD
            assert robot.key == "" and "a DTD or entity declaration" in str(robot), str(robot)


@pytest.mark.parametrize(
    "encoding, declared",
    [
        ("utf-8", None),
        ("utf-8", "UTF-8"),
        ("utf-16", None),
        ("utf-16-be", "UTF-16"),
        ("latin-1", "ISO-8859-1"),
        ("cp1252", "windows-1252"),
    ],
)
def test_without_a_dtd_a_file_in_an_encoding_expat_reads_is_the_arm(tmp_path, encoding, declared):
    """The property above is not empty: these files are read."""
    head = '<?xml version="1.0"?>' if declared is None else f'<?xml version="1.0" encoding="{declared}"?>'
    robot = read(tmp_path, ARM.replace('<?xml version="1.0"?>', head).encode(encoding))
    assert not isinstance(robot, RobotFileError), str(robot)
    assert robot.coordinates == ("j1", "j2", "j3")


REFERENCES = ["&amp;", "&lt;", "&#10;", "&#x2028;", "&#x85;", "&#27;", "&#0;", "&m;", "&#xD800;", "]]>", "<!--", "<"]


@FUZZ
@given(
    name=st.sampled_from(["l1", "l2", "j2", "arm"]),
    inserted=st.lists(st.one_of(st.sampled_from(REFERENCES), st.text(max_size=3)), min_size=1, max_size=4),
)
def test_entities_and_character_references_in_names_give_a_robot_or_one_line(tmp_path_factory, name, inserted):
    text = ARM.replace(f'"{name}"', f'"{name}{"".join(inserted)}"')
    robot = read(tmp_path_factory.mktemp("fuzz"), text)  # one line, checked by read
    if not isinstance(robot, RobotFileError):
        assert len(robot.coordinates) == 3


@pytest.mark.slow
@settings(FUZZ, max_examples=8)
@given(position=st.integers(0, len(ARM)), inserted=st.text(min_size=1, max_size=12))
def test_analyze_a_urdf_with_characters_inserted(tmp_path_factory, position, inserted):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "arm.urdf").write_text(ARM[:position] + inserted + ARM[position:])
    result = run_eectl(["analyze", "arm.urdf", "--grid", "5", "--time-limit", "30", "--out", "out"], folder)
    assert_clean_ending(result, folder / "out")
