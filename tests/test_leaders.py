"""Leaders from SUMO's lanes (find_leaders) and through the path maps (path_leaders), at a diverge."""
from __future__ import annotations

import numpy as np

from ncl_sumo.controllers.ncl_paths import path_map
from ncl_sumo.models.leaders import find_leaders, path_leaders
from ncl_sumo.scenario import load_scenario

L = 4.5


def test_a_car_that_turned_off_at_a_diverge_still_leads_until_the_paths_part(fourarm2lane_net) -> None:
    """skewed net, ROP 0.6, seed 0 (Batch): the straight car ahead had just turned onto its own
    internal lane, SUMO's lanes no longer made it the right-turner's leader, and the right-turner
    drove into its rear. Through the path maps it stays the leader while their paths run together."""
    scen, _ = load_scenario(fourarm2lane_net)
    streams = {s.stream_id: s for j in scen.junctions for s in j.streams}
    straight, right = streams["C:W2C_0->C2E_0"], streams["C:W2C_0->C2S_0"]
    paths = [straight.path, right.path]
    s_lead = straight.junction_in_s_m + 1.5  # front just inside its own internal lane
    s = np.array([s_lead, s_lead - L - 1.0])  # the right-turner 1 m behind its rear
    k = int(np.searchsorted(straight.path.lane_start_s_m, s_lead, side="right")) - 1
    lanes = [straight.path.lane_ids[k], right.path.lane_ids[0]]
    pos = np.array([(s_lead - straight.path.lane_start_s_m[k]) / straight.path.lane_scale[k], s[1]])
    lengths = np.array([L, L])
    by_lanes, _ = find_leaders(paths, s, lanes, pos, lengths)
    assert by_lanes[1] == -1  # SUMO's lanes: the straight car is on another lane now
    cache: dict = {}
    lead, gap = path_leaders(paths, s, lengths, lambda a, b: cache.setdefault((a, b), path_map(a, b)))
    assert lead[1] == 0 and abs(gap[1] - 1.0) < 0.3 and lead[0] == -1
    # far past the diverge (the paths more than 3 m apart) it no longer leads
    far = np.array([straight.junction_out_s_m + 20.0, right.junction_in_s_m - 1.0])
    lead, _ = path_leaders(paths, far, lengths, lambda a, b: cache.setdefault((a, b), path_map(a, b)))
    assert lead[1] == -1
