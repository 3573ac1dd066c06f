"""Parameter sets: loading, derived coefficients, validation messages (issue 3, s.1 and s.6)."""

import copy
import math
import tomllib
from dataclasses import replace
from importlib import resources

import numpy as np
import pytest

import emodel
from emodel.params import Aircraft, ParameterError, load_aircraft


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("bwb6")


@pytest.fixture
def raw():
    text = (resources.files("emodel") / "data" / "bwb6.toml").read_text()
    return tomllib.loads(text)


def test_bundled_set_loads_with_the_file_values(ac):
    # expected values: emodel/data/bwb6.toml
    assert ac.name == "bwb6"
    assert ac.cell.Q_max == 3.35 and ac.motor.n_units == 6 and ac.design.NS_max == 16
    assert ac.ducted_fan.J == (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
    assert ac.missions["max_range"]["capacity_fraction"] == 0.10
    assert emodel.load_aircraft is load_aircraft


def test_load_from_path_and_from_dict_agree(tmp_path, ac, raw):
    path = tmp_path / "mine.toml"
    path.write_text((resources.files("emodel") / "data" / "bwb6.toml").read_text())
    from_file = load_aircraft(path)
    assert from_file.name == "mine"
    assert from_file.cell == ac.cell and from_file.airframe == ac.airframe
    assert Aircraft.from_dict(raw, name="bwb6") == ac


def test_replace_revalidates(ac):
    power = replace(ac, esc=replace(ac.esc, model="power"))
    assert power.esc.model == "power"
    with pytest.raises(ParameterError, match=r"^esc\.model: must be one of"):
        replace(ac.esc, model="voltage")


def test_the_aircraft_carries_its_esc_model(ac, tmp_path):
    # the default is the aircraft file's [esc] model: bwb6 says "current"; a file that says "power" says so
    assert ac.esc_model == ac.esc.model == "current"
    text = (resources.files("emodel") / "data" / "bwb6.toml").read_text()
    assert text.count('model = "current"') == 1
    (tmp_path / "ideal.toml").write_text(text.replace('model = "current"', 'model = "power"'))
    assert load_aircraft(tmp_path / "ideal.toml").esc_model == "power"
    power = ac.with_esc_model("power")
    assert power.esc_model == power.esc.model == "power" and ac.esc_model == "current"   # a copy
    assert power == replace(ac, esc=replace(ac.esc, model="power"))   # nothing else changed
    assert power.with_esc_model("current") == ac
    assert ac.with_esc_model(None) is ac and ac.with_esc_model("current") is ac
    # the settings travel together: another cell or the cells' temperature keeps the ESC model
    assert power.with_cell("INR21700-P42A").esc_model == "power"
    assert power.with_thermal().esc_model == "power" and power.without_rate_limits().esc_model == "power"


@pytest.mark.parametrize("name", ["ideal", "Power", "", 3])
def test_an_unknown_esc_model_is_one_line_naming_the_known_ones(ac, name):
    with pytest.raises(ParameterError) as info:
        ac.with_esc_model(name)
    assert str(info.value) == f"esc.model: unknown ESC model {name!r}; the ESC models are current, power"


def test_cell_coefficients_by_cramers_rule(ac):
    # independent computation: Cramer's rule on the 3x3 system of MODEL.md s.2
    c = ac.cell
    Q, I, B = c.Q_max, c.I_curve, 3.0 / c.Q_exp
    rows = [[1.0, -Q / (Q - q) * (q + I), math.exp(-B * q)] for q in (0.0, c.Q_exp, c.Q_nom)]
    rhs = [u + c.R_internal * I for u in (c.U_full, c.U_exp, c.U_nom)]

    def det(m):
        return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))

    d = det(rows)
    expected = [det([[rhs[i] if j == col else rows[i][j] for j in range(3)] for i in range(3)]) / d
                for col in range(3)]
    assert c.coefficients == pytest.approx(expected, rel=1e-12)
    assert c.B == 10.0  # 3 / Q_exp = 3 / 0.30 Ah
    # the bwb6 numbers (same computation, rounded): U_C = 4.04601 V, K = 0.0211655 V/Ah, A = 0.201672 V
    assert c.coefficients == pytest.approx((4.04601, 0.0211655, 0.201672), rel=1e-5)


def test_cell_curve_passes_through_the_datasheet_points(ac):
    # datasheet points (emodel/data/bwb6.toml [cell]) at I_curve, MODEL.md s.2
    c = ac.cell
    U = c.voltage([0.0, c.Q_exp, c.Q_nom], c.I_curve)
    np.testing.assert_allclose(U, [c.U_full, c.U_exp, c.U_nom], atol=1e-9, rtol=0)


def test_cell_voltage_falls_with_current_and_consumed_capacity(ac):
    c = ac.cell
    Q = np.linspace(0.0, 0.95 * c.Q_rated, 60)
    for I_low, I_high in ((0.67, 3.35), (3.35, 6.7)):
        assert np.all(c.voltage(Q, I_high) < c.voltage(Q, I_low))
    assert np.all(np.diff(c.voltage(Q, 1.0)) < 0)
    # static mode is affine in I_B: U_B = a - b I_B (MODEL.md s.2 with I_F = I_B)
    a, b = c.voltage_affine(1.0)
    assert c.voltage(1.0, 2.5) == pytest.approx(a - b * 2.5, rel=1e-14)


def test_fan_fit_within_0_01_of_every_table_point_and_efficiency(ac):
    # table: bwb6.toml [ducted_fan]; eta_P = J CT/(2 pi CQ), MODEL.md s.5
    fan = ac.ducted_fan
    J = np.array(fan.J)
    assert np.max(np.abs(fan.thrust_coefficient(J) - np.array(fan.CT))) < 0.01
    assert np.max(np.abs(fan.torque_coefficient(J) - np.array(fan.CQ))) < 0.01
    np.testing.assert_allclose(fan.CT_coefficients, np.polyfit(J, fan.CT, 3), rtol=1e-12)
    j = 1.3
    assert fan.efficiency(j) == pytest.approx(
        j * np.polyval(fan.CT_coefficients, j) / (2 * np.pi * np.polyval(fan.CQ_coefficients, j)), rel=1e-14)


def test_user_supplied_fan_fit_replaces_the_cubic(ac):
    fan = replace(ac.ducted_fan, fit=(lambda J: 1.2 - 0.55 * J, lambda J: 0.23 - 0.068 * J))
    assert fan.thrust_coefficient(1.0) == pytest.approx(0.65)
    assert fan.efficiency(1.0) == pytest.approx(0.65 / (2 * np.pi * 0.162))


def test_isa_density(ac):
    # closed form MODEL.md s.1 at 1000 m: 1.225 (1 - 0.0065*1000/288.15)^(9.80665/(287.05287*0.0065) - 1)
    assert ac.environment.density(1000.0) == pytest.approx(1.11164, rel=1e-5)  # ISA table 1.1117


def _with(raw, section, key, value):
    data = copy.deepcopy(raw)
    if value is _DELETE:
        del data[section][key]
    else:
        data[section][key] = value
    return data


_DELETE = object()


@pytest.mark.parametrize("section, key, value, message", [
    ("cell", "mass", _DELETE, r"^cell\.mass: missing key"),
    ("cell", "colour", "red", r"^cell\.colour: unknown key"),
    ("cell", "mass", 0.0, r"^cell\.mass: must be in \(0, 2\] kg, got 0\.0$"),
    ("cell", "Q_max", -1.0, r"^cell\.Q_max: must be in \(0, 300\] Ah, got -1\.0$"),
    ("ducted_fan", "diameter", 0.0, r"^ducted_fan\.diameter: must be in \(0, 5\] m, got 0\.0$"),
    ("motor", "KV", -0.01, r"^motor\.KV: must be in \(0, 1\] V s/rad, got -0\.01$"),
    ("airframe", "mass", "heavy", r"^airframe\.mass: expected a number"),
    ("cell", "U_exp", 4.3, r"^cell\.U_exp: datasheet points out of order"),
    ("cell", "U_nom", 2.9, r"^cell\.U_cutoff: datasheet points out of order"),
    ("cell", "Q_exp", 3.0, r"^cell\.Q_exp: datasheet points out of order"),
    ("cell", "Q_nom", 3.5, r"^cell\.Q_nom: datasheet points out of order"),
    ("ducted_fan", "J", [0.0, 1.0, 2.0], r"^ducted_fan\.J: needs at least 4 table points"),
    ("ducted_fan", "J", [0.0, 0.25, 0.5, 0.5, 1.0, 1.25, 1.5, 1.75, 2.0],
     r"^ducted_fan\.J: must be strictly increasing"),
    ("ducted_fan", "CT", [1.0, 0.9, 0.8, 0.7], r"^ducted_fan\.CT: has 4 values but J has 9"),
    ("design", "NS_min", 0, r"^design\.NS_min: must be in \[1, 1000\], got 0$"),
    ("design", "NP_min", 17, r"^design\.NP_min: must be in \[1, 16\] \(at most NP_max\), got 17$"),
    ("esc", "model", "voltage", r"^esc\.model: must be one of 'current', 'power'"),
    ("airframe", "V_min", 40.0, r"^airframe\.V_min: must be in \(0, 35\) m/s \(below V_max\), got 40\.0$"),
])
def test_validation_names_the_key(raw, section, key, value, message):
    with pytest.raises(ParameterError, match=message):
        Aircraft.from_dict(_with(raw, section, key, value))


def test_missing_and_unknown_sections(raw):
    data = copy.deepcopy(raw)
    del data["motor"]
    with pytest.raises(ParameterError, match=r"^motor: missing section"):
        Aircraft.from_dict(data)
    with pytest.raises(ParameterError, match=r"^battery: unknown section"):
        Aircraft.from_dict({**raw, "battery": {}})


def test_unknown_aircraft_name():
    with pytest.raises(ParameterError, match=r"^aircraft file not found: no-such-aircraft .*bundled: bwb6\)$"):
        load_aircraft("no-such-aircraft")


# -- files that cannot be read: one ParameterError line naming the file (issue 8 s.2) -------------

BWB6_TEXT = (resources.files("emodel") / "data" / "bwb6.toml").read_text()


def _refused(path):
    with pytest.raises(ParameterError) as info:
        load_aircraft(path)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_source_is_remembered(tmp_path, ac):
    assert ac.source == "emodel/data/bwb6.toml"
    path = tmp_path / "mine.toml"
    path.write_text(BWB6_TEXT)
    assert load_aircraft(path).source == str(path)
    assert Aircraft.from_dict(tomllib.loads(BWB6_TEXT)).source is None


def test_non_utf8_file(tmp_path):
    path = tmp_path / "latin1.toml"
    # a Latin-1 degree sign (0xb0) in a comment of the third line
    path.write_bytes(BWB6_TEXT.replace("# Reference", "# Reference \xb0", 1).encode("latin-1"))
    assert _refused(path) == f"{path}: not UTF-8 text (byte 0xb0 in line 1); save the file as UTF-8"


def test_directory_empty_file_and_comments_only(tmp_path):
    assert _refused(tmp_path) == f"{tmp_path}: is a directory, not an aircraft TOML file"
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    assert _refused(empty).startswith(f"{empty}: empty file; an aircraft file has the tables [environment], ")
    comments = tmp_path / "comments.toml"
    comments.write_text("# nothing here yet\n")
    assert _refused(comments).startswith(f"{comments}: no sections; an aircraft file has the tables [environment]")


def test_toml_syntax_error_gives_the_line(tmp_path):
    path = tmp_path / "broken.toml"
    lines = BWB6_TEXT.splitlines()
    number = next(i for i, line in enumerate(lines) if line.startswith("S = 1.6"))
    lines[number] = "S 1.6"                  # '=' missing
    path.write_text("\n".join(lines))
    assert _refused(path).startswith(f"{path}: not valid TOML: ") and f"(at line {number + 1}, column" in _refused(path)


def test_byte_order_mark_is_accepted(tmp_path, ac):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + BWB6_TEXT.encode())
    assert load_aircraft(path) == replace(ac, name="bom")


def test_a_bad_key_in_a_file_names_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BWB6_TEXT.replace("U_exp = 4.00", "U_exp = 4.30"))
    assert _refused(path).startswith(f"{path}: cell.U_exp: datasheet points out of order: "
                                     "need U_full > U_exp > U_nom > U_cutoff, so U_exp in (3.45, 4.2) V")
    path.write_text(BWB6_TEXT + "\n[battery]\ncells = 60\n")
    assert _refused(path).startswith(f"{path}: battery: unknown section (known: environment, ")


def test_the_catalogue_file_is_not_an_aircraft():
    assert _refused("cells").startswith("aircraft file not found: cells (and no bundled aircraft of that name; bundled: bwb6)")
