"""The edge classifier: reference parameter counts, causality, padding and batching invariance."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from rex.model import ClassifierConfig, EdgeClassifier, collate, examples_from_routes  # noqa: E402
from rex.model.config import ModelConfigError  # noqa: E402
from rex.problems import generate  # noqa: E402
from rex.solvers import OrToolsSolver  # noqa: E402


@pytest.mark.parametrize(
    ("problem", "count"),
    [("tsptw", 449_154), ("pctsp", 449_282), ("pctsptw", 449_795), ("cvrp", 449_026)],
)
def test_ec_parameter_count_matches_the_reference(problem, count):
    """H = 128: the counts of the reference code"""
    assert EdgeClassifier(ClassifierConfig(problem)).parameter_count() == count


def test_ablation_parameter_counts_match_the_reference():
    """EC^-enc and EC^-dec for TSPTW (the reference code's counts)."""
    assert (
        EdgeClassifier(ClassifierConfig("tsptw", node_encoder="mlp")).parameter_count() == 283_010
    )
    assert EdgeClassifier(ClassifierConfig("tsptw", decoder="mlp")).parameter_count() == 299_522


def test_layer_norms_start_at_one_and_zero():
    """Not the reference's U(±1/sqrt(d)) LayerNorm weights."""
    model = EdgeClassifier(ClassifierConfig("tsptw"))
    norms = [m for m in model.modules() if isinstance(m, torch.nn.LayerNorm)]
    assert norms and all(bool((m.weight == 1).all() and (m.bias == 0).all()) for m in norms)


@pytest.mark.parametrize(
    "bad",
    [
        {"problem": "tsp"},
        {"problem": "tsptw", "decoder": "lstm"},
        {"problem": "tsptw", "hidden": 100, "heads": 8},
        {"problem": "tsptw", "dropout": 1.5},
        {"problem": "tsptw", "positional_encoding": "learned"},
        {"problem": "tsptw", "decoder": "mlp", "positional_encoding": "sincos"},
    ],
)
def test_bad_settings_are_named(bad):
    """An unknown problem, decoder, indivisible width or dropout is refused."""
    with pytest.raises(ModelConfigError, match=next(k for k in reversed(bad))):
        ClassifierConfig(**bad)


def tsptw_examples(count=3, customers=8):
    solver = OrToolsSolver(time_limit=None, solution_limit=20)
    out = []
    for seed in range(count):
        inst = generate("tsptw", customers, seed)
        out.append(examples_from_routes(inst, solver.solve(inst).routes))
    return out


@pytest.mark.parametrize("positions", ["none", "sincos"])
def test_decoder_is_causal(positions):
    """Changing the state at step 5 leaves the outputs of steps 0-4 unchanged."""
    torch.manual_seed(0)
    model = EdgeClassifier(ClassifierConfig("tsptw", positional_encoding=positions)).eval()
    batch = collate(tsptw_examples(1))
    with torch.no_grad():
        before = model(batch)
        batch.states[0, 5:] += 3.0
        after = model(batch)
    assert torch.allclose(before[0, :5], after[0, :5], atol=1e-5)
    assert not torch.allclose(before[0, 5:], after[0, 5:], atol=1e-3)


def test_a_whole_route_decoder_lets_early_steps_see_later_ones():
    """decoder_causal=False: changing step 5 changes step 0's output too."""
    torch.manual_seed(0)
    model = EdgeClassifier(ClassifierConfig("tsptw", decoder_causal=False)).eval()
    batch = collate(tsptw_examples(1))
    with torch.no_grad():
        before = model(batch)
        batch.states[0, 5:] += 3.0
        after = model(batch)
    assert not torch.allclose(before[0, :5], after[0, :5], atol=1e-3)


@pytest.mark.parametrize(
    ("causal", "positions"), [(True, "none"), (False, "none"), (True, "sincos")]
)
def test_padding_never_changes_a_route_s_outputs(causal, positions):
    """A short route batched with longer ones gives the logits it gives alone."""
    torch.manual_seed(0)
    config = ClassifierConfig("tsptw", decoder_causal=causal, positional_encoding=positions)
    model = EdgeClassifier(config).eval()
    short = tsptw_examples(1, customers=5)[0]
    longer = tsptw_examples(2, customers=9)
    with torch.no_grad():
        alone = model(collate([short]))
        mixed = model(collate([short, *longer]))
    steps = len(short.tails[0])
    assert mixed.shape[1] > steps
    assert torch.allclose(alone[0, :steps], mixed[0, :steps], atol=1e-5)


def test_sinusoidal_positions_follow_the_reference_formula():
    """Even widths sin(t / 10000^(2i/H)), odd widths the cosine; position 0 is (0, 1, 0, 1...)."""
    from rex.model.classifier import sinusoidal_positions

    table = sinusoidal_positions(30, 16)
    assert table.shape == (30, 16)
    assert torch.equal(table[0, 0::2], torch.zeros(8)) and torch.equal(
        table[0, 1::2], torch.ones(8)
    )
    t, i = 7, 3
    angle = torch.tensor(t / 10000 ** (2 * i / 16))
    assert torch.isclose(table[t, 2 * i], torch.sin(angle), atol=1e-6)
    assert torch.isclose(table[t, 2 * i + 1], torch.cos(angle), atol=1e-6)


@pytest.mark.parametrize("problem", ["tsptw", "cvrp"])
def test_sincos_positions_change_the_logits_but_not_the_parameter_count(problem):
    """The same weights give other logits with positions added; no parameter is added."""
    torch.manual_seed(0)
    plain = EdgeClassifier(ClassifierConfig(problem)).eval()
    positioned = EdgeClassifier(ClassifierConfig(problem, positional_encoding="sincos")).eval()
    positioned.load_state_dict(plain.state_dict())
    assert positioned.parameter_count() == plain.parameter_count()
    batch = collate(tsptw_examples(2))
    if problem == "cvrp":
        inst = generate("cvrp", 10, 1)
        routes = OrToolsSolver(time_limit=None, solution_limit=20).solve(inst).routes
        batch = collate([examples_from_routes(inst, routes)])
    with torch.no_grad():
        assert not torch.allclose(plain(batch), positioned(batch), atol=1e-3)


def test_cvrp_routes_of_one_instance_share_one_encoded_graph():
    """Three vehicle routes of one instance: one graph in the batch, same logits as one-by-one."""
    torch.manual_seed(0)
    inst = generate("cvrp", 20, 3)
    routes = OrToolsSolver(time_limit=None, solution_limit=50).solve(inst).routes
    assert len(routes) >= 2
    model = EdgeClassifier(ClassifierConfig("cvrp")).eval()
    together = collate([examples_from_routes(inst, routes, join_vehicles=False)])
    assert together.graphs.shape[0] == 1 and together.num_routes == len(routes)
    with torch.no_grad():
        logits = model(together)
        for i, route in enumerate(routes):
            single = model(collate([examples_from_routes(inst, [route], join_vehicles=False)]))
            k = len(route) - 1
            assert torch.allclose(single[0, :k], logits[i, :k], atol=1e-5)


def test_fused_layers_compute_what_torch_transformer_layers_compute():
    """The SDPA path equals nn.TransformerEncoder on the same weights (causal and padded)."""
    from torch import nn

    from rex.model.classifier import _encoder_layer, _transformer
    from rex.model.config import ClassifierConfig

    torch.manual_seed(0)
    encoder = _transformer(ClassifierConfig(problem="tsptw", hidden=32, heads=4, feedforward=48))
    x = torch.randn(3, 7, 32)
    padding = torch.zeros(3, 7, dtype=torch.bool)
    padding[1, 5:] = True
    causal = nn.Transformer.generate_square_subsequent_mask(7)
    for train_mode in (True, False):
        encoder.train(train_mode)
        ours_causal, ours_padded = x, x
        for layer in encoder.layers:
            ours_causal = _encoder_layer(layer, ours_causal, causal=True)
            ours_padded = _encoder_layer(layer, ours_padded, padding=padding)
        theirs_causal = encoder(x, mask=causal, is_causal=True)
        theirs_padded = encoder(x, src_key_padding_mask=padding)
        assert torch.allclose(ours_causal, theirs_causal, atol=1e-5)
        real = ~padding
        assert torch.allclose(ours_padded[real], theirs_padded[real], atol=1e-5)


def test_joined_cvrp_routes_let_later_vehicles_see_earlier_ones():
    """One sequence per instance: vehicle 1 alone is unchanged (causal), later ones see more;
    classify hands back one label sequence per vehicle route."""
    from rex.model import classify

    torch.manual_seed(0)
    inst = generate("cvrp", 20, 3)
    routes = OrToolsSolver(time_limit=None, solution_limit=50).solve(inst).routes
    model = EdgeClassifier(ClassifierConfig("cvrp")).eval()
    joined = examples_from_routes(inst, routes)
    assert len(joined.tails) == 1 and joined.pieces == tuple(len(r) - 1 for r in routes)
    with torch.no_grad():
        logits = model(collate([joined]))[0]
        first = model(collate([examples_from_routes(inst, [routes[0]])]))[0]
        k = len(routes[0]) - 1
        assert torch.allclose(first[:k], logits[:k], atol=1e-5)
        second = model(collate([examples_from_routes(inst, [routes[1]])]))[0]
        m = len(routes[1]) - 1
        assert not torch.allclose(second[:m], logits[k : k + m], atol=1e-4)
    predicted = classify(model, [joined])[0]
    assert [len(x) for x in predicted.labels] == [len(r) - 1 for r in routes]


def test_attention_runs_in_fp32_under_cpu_bf16_autocast():
    """Under bf16 autocast on CPU, attention is fp32 SDPA of the upcast inputs; gradients flow."""
    import torch.nn.functional as F

    from rex.model.classifier import _attention

    torch.manual_seed(0)
    q, k, v = (torch.randn(2, 4, 9, 8).to(torch.bfloat16).requires_grad_() for _ in range(3))
    with torch.autocast("cpu", dtype=torch.bfloat16):
        ours = _attention(q, k, v, None, 0.0, True)
    expected = F.scaled_dot_product_attention(q.float(), k.float(), v.float(), is_causal=True)
    assert ours.dtype == torch.bfloat16
    assert torch.equal(ours, expected.to(torch.bfloat16))
    ours.float().sum().backward()
    assert all(t.grad is not None and torch.isfinite(t.grad).all() for t in (q, k, v))


def test_bf16_autocast_logits_stay_close_to_fp32():
    """The mixed-precision forward of a whole classifier is within bf16 rounding of fp32."""
    instance = generate("tsptw", 12, seed=4)
    route = OrToolsSolver(time_limit=None, solution_limit=20).solve(instance).route
    batch = collate([examples_from_routes(instance, [route])])
    torch.manual_seed(0)
    model = EdgeClassifier(ClassifierConfig(problem="tsptw")).eval()
    with torch.no_grad():
        full = model(batch)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            mixed = model(batch).float()
    assert (mixed - full).abs().max() < 0.05 * full.abs().max()


def test_weights_altered_on_disk_are_refused(tmp_path):
    """A flipped byte inside a saved tensor: load_classifier refuses it by the saved digest."""
    import pytest
    import torch

    from rex.errors import RexError
    from rex.model import ClassifierConfig, EdgeClassifier, load_classifier, save_classifier

    path = tmp_path / "classifier.pt"
    save_classifier(EdgeClassifier(ClassifierConfig(problem="tsptw", hidden=16, heads=2)), path)
    load_classifier(path)  # intact: loads
    saved = torch.load(path, weights_only=True)
    name = sorted(saved["state_dict"])[0]
    saved["state_dict"][name].view(-1)[0] += 1.0  # as a flipped bit would, digest kept
    torch.save(saved, path)
    with pytest.raises(RexError, match="do not match the digest"):
        load_classifier(path)


def test_a_classifier_of_another_problem_is_refused_by_scoring_and_explaining():
    """One check: a CVRP classifier on TSPTW routes is refused before any forward pass."""
    import pytest

    from rex.errors import RexError
    from rex.model import ClassifierConfig, EdgeClassifier
    from rex.model.classifier import check_fits

    cvrp = EdgeClassifier(ClassifierConfig(problem="cvrp", hidden=16, heads=2))
    with pytest.raises(RexError, match="trained on cvrp, the routes are tsptw"):
        check_fits(cvrp, "tsptw")
    from pipeline.table1.evaluation import score_classifier
    from rex.problems import generate
    from rex.solvers import make_solver

    inst = generate("tsptw", 6, 1)
    route = make_solver("pyvrp", iterations=20).solve(inst).routes
    from pipeline.dataset.shards import Sample

    sample = Sample("x", inst, route, tuple(tuple(0 for _ in r[1:]) for r in route))
    with pytest.raises(RexError, match="trained on cvrp"):
        score_classifier(cvrp, "cvrp model", [sample], "test")


def test_the_training_size_travels_with_the_weights(tmp_path):
    """Saved with its training N, a classifier loads with it, keeps it when saved again; older files say None."""
    from rex.model import ClassifierConfig, EdgeClassifier, load_classifier, save_classifier

    model = EdgeClassifier(ClassifierConfig(problem="tsptw", hidden=16, heads=2))
    save_classifier(model, tmp_path / "a.pt", trained_customers=20)
    loaded = load_classifier(tmp_path / "a.pt")
    assert loaded.trained_customers == 20
    save_classifier(loaded, tmp_path / "b.pt")
    assert load_classifier(tmp_path / "b.pt").trained_customers == 20
    save_classifier(EdgeClassifier(model.config), tmp_path / "c.pt")
    assert load_classifier(tmp_path / "c.pt").trained_customers is None
