"""crossing_env.costs.CostModel: prices, traffic cost and failure criteria in closed form."""

from __future__ import annotations

import pytest

from crossing_env.costs import ACTIONS, CostModel
from sim_core.validate import ParameterError


def test_cost_model_closed_forms():
    c = CostModel()
    for a in ACTIONS:
        assert c.action_cost(a) == getattr(c, f"{a}_cost") + 2000.0 * getattr(c, f"{a}_possession_h")
    assert c.action_cost("weld") == 6000 + 2000 * 6
    assert c.failure_cost() == 90_000 + 2000 * 10 + 50_000
    # 5 MGT at impact ratio 1.5 with the nose at half its limit, the wing rail at its limit, no settlement
    expected = 5 * (60 * 1.5**3 + 400 * (0.25 + 1.0))
    assert c.traffic_cost(5.0, 1.5, 3e-3, 6e-3, 0.0) == pytest.approx(expected)
    assert c.traffic_cost(0.0, 1.5, 3e-3, 6e-3, 0.0) == 0.0
    assert c.failed(1.5, 3e-3, 5.9e-3, 9e-3) == ()
    reasons = c.failed(4.2, 6e-3, 1e-3, 12e-3)
    assert len(reasons) == 3 and "nose height loss 6.00 mm >= 6.00 mm" in reasons
    assert any(r.startswith("differential settlement 12.00 mm") for r in reasons)
    with pytest.raises(ParameterError, match="action must be one of"):
        c.action_cost("renew")
    with pytest.raises(ParameterError, match="impact_ratio must be > 0"):
        c.traffic_cost(1.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ParameterError, match=r"CostModel.height_loss_limit_m must lie in \[0.0001, 0.05\] m"):
        CostModel(height_loss_limit_m=0.0)
