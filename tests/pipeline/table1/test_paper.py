"""The paper's Table 1: which of its sizes a dataset is set beside, and where the task differs."""

from __future__ import annotations

import pytest

from pipeline.table1.paper import paper_f1, paper_size, task_difference


def test_nineteen_tsptw_customers_are_the_papers_tsptw_20():
    """The paper's N counts the depot for TSPTW only: 19 customers -> TSPTW-20 (94.5)."""
    assert paper_size("tsptw", 19) == 20 and paper_f1("tsptw", 19, "ec_ce") == 94.5
    assert paper_size("tsptw", 20) == 20 and paper_f1("tsptw", 20, "ec_ce") == 94.5
    assert paper_size("tsptw", 49) == 50 and paper_size("cvrp", 20) == 20
    assert paper_f1("pctsp", 19, "ec_ce") is None  # no such size in the paper


@pytest.mark.parametrize(
    ("problem", "customers", "kept", "says"),
    [
        ("tsptw", 20, "unserved", "19 customers and the depot"),
        ("tsptw", 19, "unserved", None),
        ("pctsp", 20, "unserved", None),
        ("pctsptw", 20, "unserved", "compare with the PCTSP"),
        ("pctsptw", 20, "pctsp", None),  # the reference code's rule: the paper's task
        ("cvrp", 20, "unserved", "leave out the customers earlier vehicles served"),
        ("cvrp", 20, "reference", None),
        ("tsptw", 30, "unserved", None),  # the paper has no TSPTW-30 or -31 to differ from
    ],
)
def test_the_task_difference_is_named_where_there_is_one(problem, customers, kept, says):
    """Each way rex's task differs from the paper's is said; the same task says nothing."""
    rules = {"pctsptw_compared": kept} if problem == "pctsptw" and kept == "pctsp" else {}
    found = task_difference(problem, customers, "unserved" if rules else kept, **rules)
    assert found is None if says is None else says in found


def test_every_size_of_the_papers_tables_is_here():
    """Tables 1 and 2 hold all four problems at N = 20 and 50 (PCTSP-50's EC_ce 84.8, PCTSPTW-50's
    69.2), and each Table-2 ratio sums to 100 % in as many classes as the problem has."""
    from pipeline.table1.paper import PAPER, PAPER_CLASS_RATIOS, paper_class_ratio
    from rex.problems.compared import CLASS_NAMES

    sizes = {(problem, n) for problem in CLASS_NAMES for n in (20, 50)}
    assert set(PAPER) == set(PAPER_CLASS_RATIOS) == sizes
    assert paper_f1("pctsp", 50, "ec_ce") == 84.8 and paper_f1("pctsptw", 50, "ec_ce") == 69.2
    for (problem, _), ratio in PAPER_CLASS_RATIOS.items():
        assert len(ratio) == len(CLASS_NAMES[problem]) and abs(sum(ratio) - 100) < 0.15
    assert paper_class_ratio("tsptw", 49) == (35.0, 65.0) and paper_class_ratio("cvrp", 30) is None
