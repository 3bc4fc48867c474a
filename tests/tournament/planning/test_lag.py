"""Where a team's units are headed when its observations lag behind its orders."""

from __future__ import annotations

import numpy as np

from tournament.planning.lag import LAG_MEMORY, OrdersInFlight


def test_nothing_sent_nothing_lags(thesis):
    seen = np.array([thesis.sector(2, 2), thesis.sector(8, 8)])
    own, late = OrdersInFlight().plan_from(thesis, seen)
    assert own.tolist() == seen.tolist() and late == 0.0


def test_units_are_planned_from_where_the_last_orders_take_them(thesis):
    orders = OrdersInFlight()
    older = np.array([thesis.sector(2, 2), thesis.sector(8, 8)])
    last = np.array([thesis.sector(2, 3), thesis.sector(9, 9)])
    orders.remember(older)
    assert orders.remember(last) is last
    own, late = orders.plan_from(thesis, older)  # seen where the order before last put them
    assert own.tolist() == last.tolist() and late == 1.0
    lost = older.copy()
    lost[1] = thesis.sector(12, 12)  # far from its last order: that order was lost
    own, late = orders.plan_from(thesis, lost)
    assert own.tolist() == [last[0], lost[1]]
    assert late == 0.5  # the median of the lags measured: 1, then 0 (no order fits)


def test_the_lag_is_the_median_of_the_last_steps(thesis):
    orders = OrdersInFlight()
    for step in range(12):
        orders.remember(np.array([thesis.sector(step % 10, 5)]))
    seen = orders.sent[-3]
    for _ in range(LAG_MEMORY):
        _, late = orders.plan_from(thesis, seen)
    assert late == 2.0 and len(orders.lags) == LAG_MEMORY
    assert len(orders.sent) == LAG_MEMORY
