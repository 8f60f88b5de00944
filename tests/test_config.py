"""Configuration: defaults are the paper's reference state, errors name key/value/range."""

import math
import tomllib

import pytest

from drivengas import config as C


def test_defaults_are_the_reference_state():
    cfg = C.load_config()
    assert cfg.n_particles == 3000
    assert cfg.box == (200.0, 200.0)
    assert cfg.alpha == 0.8 and cfg.alpha_wall == 0.8
    assert cfg.phi == pytest.approx(3000 * math.pi / 200**2)
    box, shapes = cfg.geometry()
    assert [s.radius for s in shapes] == [10.0, 10.0]
    assert shapes[1].x - shapes[0].x == 30.0


def test_toml_round_trip(tmp_path):
    cfg = C.load_config(
        assignments=[
            "system.box=[150.0, 120.0]",
            'intruders=[{shape="ellipse", x=50, y=60, a=10, b=5, theta=30}]',
            "bath.noise=0.2",
            "run.seed=7",
        ]
    )
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert C.load_config(path) == cfg
    assert C.config_from_mapping(tomllib.loads(cfg.to_toml())) == cfg
    shape = cfg.geometry()[1][0]
    assert shape.theta == pytest.approx(math.radians(30))


def test_phi_sets_n_particles():
    cfg = C.load_config(assignments=["system.phi=0.3", "intruders=[]"])
    assert cfg.n_particles == round(0.3 * 200**2 / math.pi)
    assert cfg.intruders == ()


@pytest.mark.parametrize("box", [200.0, 173.0])
def test_phi_at_the_limit_is_accepted_when_only_rounding_exceeds_it(box):
    # without intruders phi = 0.70 is the gas's own fraction and allowed, but
    # round(0.70 * 200^2 / pi) = 8913 disks would be 0.700025: N is capped
    cfg = C.load_config(assignments=[f"system.box={box}", "intruders=[]", "system.phi=0.70"])
    assert cfg.n_particles == math.floor(0.70 * box**2 / math.pi)
    assert cfg.n_particles * math.pi / box**2 <= C.MAX_GAS_PHI
    # below the limit N is rounded, not floored (0.3 * 200^2 / pi = 3819.7)
    cfg = C.load_config(assignments=[f"system.box={box}", "intruders=[]", "system.phi=0.3"])
    assert cfg.n_particles == round(0.3 * box**2 / math.pi)


def test_phi_whose_gas_fraction_exceeds_the_limit_is_refused():
    # a tiny intruder: phi = 0.70 of the box is 0.7000001 of the free area
    tiny = 'intruders=[{shape="disk", x=50, y=50, radius=0.05}]'
    with pytest.raises(C.ConfigError, match="outside the intruders"):
        C.load_config(assignments=[tiny, "system.phi=0.70"])


@pytest.mark.parametrize(
    ("assignment", "words"),
    [
        ("system.alpha=2", ["system.alpha", "2", "(0, 1]"]),
        ("system.alpha=0", ["system.alpha", "(0, 1]"]),
        ("bath.dt=-1", ["bath.dt", "-1"]),
        ("system.n_particles=2.5", ["system.n_particles", "integer"]),
        ("system.box=[1, 2, 3]", ["system.box"]),
        ('intruders=[{shape="disk", x=1, y=1}]', ["intruders[0].radius"]),
        ('intruders=[{shape="cube", x=1, y=1}]', ["intruders[0].shape", "cube"]),
        ('intruders=[{shape="ellipse", x=50, y=50, a=2, b=5}]', ["intruders[0].b"]),
        ("intruders=[{x=50, y=50, radius=10}, {x=60, y=50, radius=10}]", ["overlap"]),
        ("system.box=100", ["intruders[0].y = 100", "outside the box"]),
        ("run.interval=1e5", ["run.interval"]),
        ("system.temperature=0", ["system.temperature"]),
        ("system.phi=0.70", ["system.phi = 0.7", "0.7112", "outside the intruders"]),
        ("system.n_particles=9000", ["system.n_particles = 9000", "at most"]),
    ],
)
def test_bad_values(assignment, words):
    with pytest.raises(C.ConfigError) as info:
        C.load_config(assignments=[assignment])
    for word in words:
        assert word in str(info.value)


def test_unknown_keys_and_sections(tmp_path):
    with pytest.raises(C.ConfigError, match="system.foo"):
        C.load_config(assignments=["system.foo=1"])
    path = tmp_path / "c.toml"
    path.write_text("[sytem]\nalpha = 0.5\n")
    with pytest.raises(C.ConfigError, match=r"\[sytem\]"):
        C.load_config(path)
    path.write_text("[system]\nalpah = 0.5\n")
    with pytest.raises(C.ConfigError, match="system.alpah"):
        C.load_config(path)
    path.write_text("[system]\nphi = 0.3\nn_particles = 10\n")
    with pytest.raises(C.ConfigError, match="not both"):
        C.load_config(path)
    path.write_text("[system\n")
    with pytest.raises(C.ConfigError, match="TOML"):
        C.load_config(path)
    with pytest.raises(C.ConfigError, match="does not exist"):
        C.load_config(tmp_path / "missing.toml")


def test_set_value_must_be_toml():
    with pytest.raises(C.ConfigError, match="TOML value"):
        C.parse_assignment("system.alpha=zero point eight")
    with pytest.raises(C.ConfigError, match="section.key=value"):
        C.parse_assignment("system.alpha")


def test_every_key_is_documented():
    text = C.describe_keys()
    for key in C.KEYS:
        assert key.path in text and key.doc
        assert key.unit is not None


def test_keys_show_their_defaults_in_both_dimensions_and_what_is_allowed():
    """``drivengas config`` and the reference table share one text of each default and range."""
    keys = {key.path: key for key in C.KEYS}
    assert keys["system.box"].default_text() == "200.0 (3D: 40.0)"
    assert keys["intruders"].default_text().endswith("(3D: none)")
    assert "disk of radius 10.0 at (85.0, 100.0)" in keys["intruders"].default_text()
    assert keys["run.structure_every"].default_text() == "10 (3D: 0)"
    assert keys["system.phi"].default_text() == "unset"
    assert keys["bath.remove_mean_kick"].allowed_text() == "true, false"
    assert keys["intruders"].allowed_text().startswith("an array of tables")
    assert keys["run.seed"].allowed_text() == "[0, 2^63 - 1]"
    text = C.describe_keys()
    assert "a finite number" not in text  # every key has a range or a kind of its own
    assert "default 200.0 (3D: 40.0)  allowed (0, inf)" in text


@pytest.mark.parametrize("seed", [2**53 + 1, 8781479592416072260, 2**63 - 1])
def test_an_integer_above_2_53_is_read_exactly_and_round_trips(seed):
    """A sweep's replica seeds lie in [0, 2^63): as floats they would be rounded."""
    config = C.config_from_mapping({"run": {"seed": seed}})
    assert config.seed == seed and type(config.seed) is int
    again = C.config_from_mapping(tomllib.loads(config.to_toml()))
    assert again == config


def test_an_integer_just_past_its_bound_is_refused_exactly():
    with pytest.raises(C.ConfigError, match=r"run.seed = 9223372036854775808 is outside"):
        C.config_from_mapping({"run": {"seed": 2**63}})


def test_config_of_result_reads_the_stored_toml():
    config = C.load_config(assignments=["system.alpha=0.9", "intruders=[]"])
    assert C.config_of_result({"config_toml": config.to_toml()}) == config
    with pytest.raises(C.ConfigError, match="not a drivengas result"):
        C.config_of_result({})
