"""Algorithm 1: the list A of stable-configuration sets (:mod:`hexrun.stable_list.populate`)
and the pools of KD-tree leaves its query searches (:mod:`hexrun.stable_list.pools`)."""

from hexrun.stable_list.populate import Candidate as Candidate
from hexrun.stable_list.populate import StableList as StableList
