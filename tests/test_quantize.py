import math

import numpy as np
import pytest
import yaml

from qann_pipeline.core.config import ConfigError, parse
from qann_pipeline.learners.quantize import QuantizationConfig, Quantizer

PRESETS = {name: yaml.safe_load(open(f"conf/quantization/{name}.yaml")) for name in ("paper", "signed", "fine")}


def test_paper_preset_has_2304_states():
    q = Quantizer(parse(QuantizationConfig, PRESETS["paper"], "quantization"))
    assert q.n_states == 2**8 * 3 * 3 == 2304
    assert q.n_levels == [2] * 8 + [3, 3]


def test_state_counts_follow_presets():
    assert Quantizer(parse(QuantizationConfig, PRESETS["signed"], "quantization")).n_states == 2**8 * 3 * 5
    assert Quantizer(parse(QuantizationConfig, PRESETS["fine"], "quantization")).n_states == 3**8 * 4 * 7


@pytest.mark.parametrize("name", ["paper", "signed"])
def test_every_id_round_trips(name):
    q = Quantizer(parse(QuantizationConfig, PRESETS[name], "quantization"))
    centres = q.centres()
    levels = q.all_levels()
    for s in range(q.n_states):
        lv = q.decode(s)
        assert q.encode(lv) == s
        assert list(levels[s]) == lv
        obs = [centres[k][lv[k]] for k in range(10)]
        assert q.state_id(obs) == s  # the level centres quantize back to their state
    assert np.array_equal(q.state_ids(np.array([[c[0] for c in centres]])), [0])


def test_edges_fall_into_the_right_level():
    q = Quantizer(QuantizationConfig(sonar_edges=(0.75,), goal_distance_edges=(1.0, 3.0), bearing_edges=(0.3, 1.5)))
    base = [5.0] * 8 + [5.0, 0.0]
    assert q.levels(base) == [1] * 8 + [2, 0]
    cases = [(0, 0.7499, 0), (0, 0.75, 1), (8, 0.999, 0), (8, 1.0, 1), (8, 2.99, 1), (8, 3.0, 2),
             (9, 0.29, 0), (9, 0.3, 1), (9, -0.3, 1), (9, -1.6, 2), (9, math.pi - 1e-9, 2)]
    for k, value, level in cases:
        obs = list(base)
        obs[k] = value
        assert q.levels(obs)[k] == level, (k, value)
        assert q.decode(q.state_id(obs))[k] == level


def test_signed_bearing_tells_left_from_right():
    q = Quantizer(parse(QuantizationConfig, PRESETS["signed"], "quantization"))
    left = [5.0] * 8 + [2.0, 1.0]
    right = [5.0] * 8 + [2.0, -1.0]
    assert q.state_id(left) != q.state_id(right)
    paper = Quantizer(parse(QuantizationConfig, PRESETS["paper"], "quantization"))
    assert paper.state_id(left) == paper.state_id(right)


def test_vectorised_equals_scalar():
    rng = np.random.default_rng(0)
    obs = np.column_stack([rng.uniform(0.1, 5.0, (500, 8)), rng.uniform(0, 14, 500), rng.uniform(-math.pi, math.pi, 500)])
    for name in PRESETS:
        q = Quantizer(parse(QuantizationConfig, PRESETS[name], "quantization"))
        assert q.state_ids(obs).tolist() == [q.state_id(o) for o in obs.tolist()]
        assert q.state_ids(obs).max() < q.n_states


@pytest.mark.parametrize("override,key", [
    ({"sonar_edges": [1.0, 0.5]}, "quantization.sonar_edges: edges must be strictly increasing"),
    ({"sonar_edges": [0.5, 0.5]}, "quantization.sonar_edges: edges must be strictly increasing"),
    ({"sonar_edges": [-0.5]}, "quantization.sonar_edges: edges must lie strictly inside"),
    ({"goal_distance_edges": [0.0, 2.0]}, "quantization.goal_distance_edges: edges must lie strictly inside"),
    ({"bearing_edges": [0.3, 4.0]}, "quantization.bearing_edges: edges must lie strictly inside"),
    ({"bearing_edges": [-0.3, 0.3]}, "quantization.bearing_edges: edges must lie strictly inside"),  # unsigned
    ({"bearing_edges": "0.3"}, "quantization.bearing_edges: expected a list"),
    ({"levels": 3}, "quantization.levels: unknown key"),
])
def test_bad_edges_are_config_errors(override, key):
    data = dict(PRESETS["paper"], **override)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.").replace("(", r"\(")):
        parse(QuantizationConfig, data, "quantization")


def test_empty_edges_mean_one_level():
    q = Quantizer(QuantizationConfig(sonar_edges=(), goal_distance_edges=(1.0,), bearing_edges=()))
    assert q.n_states == 2
