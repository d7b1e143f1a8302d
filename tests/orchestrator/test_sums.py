"""[[connections]] from = [a, b, ...]: an input fed by the sum of several outputs, a vector element by element,
through the real master on real FMUs (tests/fmus/vector_echo.py); an input element fed by two connections is
refused, whether they name it as ``u`` or as ``u[1]``."""
import re

import pytest

from orchestrator.cosim.master import run
from orchestrator.system.scenario import ScenarioError, parse_scenario


@pytest.fixture(scope="module")
def echo(test_fmu):
    return test_fmu("fmus/vector_echo.py")


def _scenario(echo, connections):
    fmus = {name: {"fmu": str(echo), "parameters": {"b1": b1, "b2": b2}}
            for name, b1, b2 in (("a", 1.0, 2.0), ("c", 10.0, 20.0), ("s", 0.0, 0.0))}
    return parse_scenario({"master": {"start_time": 0.0, "stop_time": 0.01, "step_size": 1e-3},
                           "fmus": fmus, "connections": connections})


def test_a_vector_input_fed_a_sum_adds_element_by_element(echo):
    """s.y[k] = a.y[k] + c.y[k] = (1 + 10, 2 + 20): each element its own sum, not all terms in the first."""
    result = run(_scenario(echo, [{"from": ["a.y", "c.y"], "to": "s.u"}]), {})
    assert result.complete
    for k, want in ((1, 11.0), (2, 22.0)):
        assert list(result.column(f"s.y[{k}]")) == [want] * len(result.data)


def test_a_sum_of_scalars_feeds_one_element(echo):
    result = run(_scenario(echo, [{"from": ["a.y[2]", "c.y[1]"], "to": "s.u[1]"}]), {})
    assert set(result.column("s.y[1]")) == {12.0} and set(result.column("s.y[2]")) == {0.0}


@pytest.mark.parametrize("connections, said", [
    ([{"from": "a.y", "to": "s.u"}, {"from": "c.y[1]", "to": "s.u[1]"}],
     "s.u[1] is fed twice, by a.y[1] and by c.y[1]"),
    ([{"from": "c.y[1]", "to": "s.u[1]"}, {"from": "a.y", "to": "s.u"}],
     "s.u[1] is fed twice, by c.y[1] and by a.y[1]"),
    ([{"from": "a.y", "to": "s.u"}, {"from": ["a.y[1]", "c.y[2]"], "to": "s.u[2]"}],
     "s.u[2] is fed twice, by a.y[2] and by a.y[1]+c.y[2]"),
])
def test_an_element_fed_by_two_connections_is_refused_naming_both(echo, connections, said):
    with pytest.raises(ScenarioError, match=re.escape(said)):
        run(_scenario(echo, connections), {})
