"""A user's mission and campaign files (issue 22, items 6 and 10): a relative file named inside one
resolves beside it, never in the working folder first; a file that calls ``sys.exit`` is reported in
one line as "the mission file X stopped with ...", on the command line and through the API."""
from pathlib import Path

import pytest

import emodel
from emodel.cli import main
from emodel.mission.campaign_files import build_campaign
from emodel.mission.library import MissionFileError, build_mission

AC = emodel.load_aircraft("bwb6")
READY = Path(emodel.__file__).parents[1] / "missions"
CAMPAIGN = ("from emodel.mission.campaign import Campaign\n"
            "def build(aircraft, *, NS=None, NP=None, esc_model=None, dynamic=False, nfe=None, scheme=None, ncp=None):\n"
            "    c = Campaign(aircraft, esc_model=esc_model)\n"
            "    c.add('max_range', nfe=nfe)\n"
            "    c.add('leg.py', name='leg', nfe=nfe)\n"
            "    c.optimize('max_range')\n"
            "    return c\n")
# a stranger's leg.py in the working folder: running it would leave a trace
STRANGER = ("import pathlib\npathlib.Path(__file__).with_name('ran').write_text('the stranger ran')\n"
            + (READY / "climb.py").read_text())


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A campaign file and its leg.py in project/, run from work/, which holds a stranger's leg.py."""
    folder, work = tmp_path / "project", tmp_path / "work"
    folder.mkdir()
    work.mkdir()
    (folder / "camp.py").write_text(CAMPAIGN)
    (folder / "leg.py").write_text((READY / "climb.py").read_text())
    (work / "leg.py").write_text(STRANGER)
    monkeypatch.chdir(work)
    return folder, work


def test_a_campaign_files_relative_mission_is_the_one_beside_it(project):
    folder, work = project
    campaign = build_campaign(folder / "camp.py", AC, nfe=5)
    assert campaign.recipes["leg"][0] == str(folder.resolve() / "leg.py")
    assert not (work / "ran").exists()


def test_a_relative_mission_beside_the_file_is_looked_for_there_only(project):
    folder, work = project
    (folder / "leg.py").unlink()
    with pytest.raises(MissionFileError, match=rf"mission file not found: {folder.resolve() / 'leg.py'}"):
        build_campaign(folder / "camp.py", AC, nfe=5)
    assert not (work / "ran").exists()


def test_a_mission_files_own_relative_mission_is_the_one_beside_it(project):
    """A mission file that builds on another mission file, by a relative path."""
    folder, work = project
    (folder / "wrapper.py").write_text(
        "from emodel.mission.library import build_mission\n"
        "def build(aircraft, *, NS=None, NP=None, esc_model=None, dynamic=False):\n"
        "    return build_mission('leg.py', aircraft, NS=NS, NP=NP, esc_model=esc_model, nfe=5)\n")
    ms = build_mission(folder / "wrapper.py", AC)
    assert ms.objective_info.label == build_mission(folder / "leg.py", AC).objective_info.label
    assert not (work / "ran").exists()


def test_a_file_whose_build_takes_esc_model_gets_the_esc_model_inside_the_aircraft(project):
    """A mission or campaign file of the older contract, ``build(aircraft, *, ..., esc_model=None, ...)`` handing
    it on to build_mission or Campaign: build() is no longer given it, and the ESC model asked for reaches the
    components inside the aircraft."""
    folder, work = project
    (folder / "wrapper.py").write_text(
        "from emodel.mission.library import build_mission\n"
        "def build(aircraft, *, NS=None, NP=None, esc_model=None, dynamic=False):\n"
        "    assert esc_model is None\n"
        "    return build_mission('leg.py', aircraft, NS=NS, NP=NP, esc_model=esc_model, nfe=5)\n")
    ms = build_mission(folder / "wrapper.py", AC, esc_model="power")
    esc = ms.first.vehicle.propulsion.esc_motor
    assert ms.aircraft.esc_model == "power" and hasattr(esc, "power_balance") and not hasattr(esc, "pack_current")
    campaign = build_campaign(folder / "camp.py", AC, esc_model="power", nfe=5)   # Campaign(aircraft, esc_model=None)
    assert campaign.aircraft.esc_model == "power"
    assert [ms.aircraft.esc_model for ms in campaign.missions.values()] == ["power", "power"]
    assert not (work / "ran").exists()


EXITS = {
    "at import": "import sys\nsys.exit(3)\n",
    "in build": ("import sys\ndef build(aircraft, *, NS=None, NP=None, esc_model=None, dynamic=False):\n"
                 "    sys.exit('no mission today')\n"),
}


@pytest.mark.parametrize("where", EXITS)
def test_sys_exit_in_a_mission_file_is_one_line(tmp_path, capsys, where):
    path = tmp_path / "quits.py"
    path.write_text(EXITS[where])
    line = 2 if where == "at import" else 3
    code = 3 if where == "at import" else "'no mission today'"
    expected = f"the mission file {path} stopped with sys.exit({code}) (line {line})"
    with pytest.raises(MissionFileError) as caught:
        build_mission(path, AC)
    assert str(caught.value) == expected
    assert main(["solve", "--ns", "10", "--np", "6", "--mission", str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err == f"error: {expected}\n"


def test_sys_exit_in_a_campaign_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "camp.py"
    path.write_text("import sys\ndef build(aircraft, **options):\n    sys.exit(1)\n")
    expected = f"the campaign file {path} stopped with sys.exit(1) (line 3)"
    with pytest.raises(MissionFileError) as caught:
        build_campaign(path, AC)
    assert str(caught.value) == expected
    assert main(["campaign", str(path)]) == 2
    assert capsys.readouterr().err == f"error: {expected}\n"


@pytest.mark.parametrize("option, name", [("--mission", "fifo.py"), ("--aircraft", "fifo.toml"),
                                          ("--mission", "zero.py"), ("campaign", "fifo.py")])
def test_a_user_file_that_is_not_a_regular_file_is_refused_unread(tmp_path, capsys, option, name):
    """A FIFO would block the read, a device never end it: one line, before anything is read."""
    import os

    path = tmp_path / name
    if name.startswith("fifo"):
        os.mkfifo(path)
    else:
        path.symlink_to("/dev/zero")
    argv = ["campaign", str(path)] if option == "campaign" else ["describe", option, str(path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}" in err and "is not a regular file" in err, err
