"""Sizes of the edge classifier: per-problem input widths and the architecture's knobs."""

from __future__ import annotations

from dataclasses import dataclass

from rex.errors import RexError, check_choice
from rex.problems import PROBLEMS

# (node feature width D, state width D_st) per problem, as the reference code has them
# (node, state) input widths, declared by each problem class
FEATURE_DIMS: dict[str, tuple[int, int]] = {
    name: cls.feature_dims for name, cls in PROBLEMS.items() if cls.feature_dims
}
NODE_ENCODERS = ("transformer", "mlp")
DECODERS = ("transformer", "mlp")
POSITIONAL_ENCODINGS = ("none", "sincos")
# training-time symmetries of the inputs (rex.model.augment applies them)
AUGMENTATIONS = ("none", "dihedral")


class ModelConfigError(RexError):
    """A classifier setting is out of range; names it."""


@dataclass(frozen=True, kw_only=True)
class Architecture:
    """The edge classifier's architecture, whatever the problem (training configs hold this).

    Parameters
    ----------
    hidden
        Embedding width H (paper: 128).
    heads, layers, feedforward, dropout
        Transformer settings shared by the node encoder and the decoder
        (paper: 8 heads, 2 layers, feed-forward width H, dropout 0).
    node_encoder
        ``"transformer"`` (the paper's EC) or ``"mlp"`` (the EC^-enc ablation,
        no interaction between nodes).
    decoder
        ``"transformer"`` (causal, the paper's EC) or ``"mlp"`` (EC^-dec:
        every edge classified on its own).
    encoder_mlp_layers, decoder_mlp_layers
        Depth of the ablations' MLPs (reference: 2 and 3).
    join_vehicles
        CVRP: classify an instance's vehicle routes as one sequence, so the
        causal decoder sees the earlier vehicles' edges (which customers they
        served: what a label's compared TSP depends on). False classifies each
        vehicle route alone, as the reference. No effect on one-vehicle problems.
    decoder_causal
        True (the paper): step t attends to steps <= t only. False lets every
        edge attend to the whole route (padding masked): legitimate when a
        complete route is explained, and what the reference's evaluation did
        in effect (the reference code: its fused path ignored the causal hint).
    positional_encoding
        ``"none"`` (the paper's text: a step's position is in its state) or
        ``"sincos"`` (the reference code's ``train.py`` default): the
        sinusoidal encoding of the step index (sine on even widths, cosine on odd,
        base 10000) added to the edge embeddings before the transformer decoder.
        It has no parameters, so the counts stay the paper's.
    """

    hidden: int = 128
    heads: int = 8
    layers: int = 2
    feedforward: int = 128
    dropout: float = 0.0
    node_encoder: str = "transformer"
    decoder: str = "transformer"
    encoder_mlp_layers: int = 2
    decoder_mlp_layers: int = 3
    join_vehicles: bool = True
    decoder_causal: bool = True
    positional_encoding: str = "none"

    def __post_init__(self) -> None:
        check_choice(self.node_encoder, NODE_ENCODERS, "model.node_encoder", ModelConfigError)
        check_choice(self.decoder, DECODERS, "model.decoder", ModelConfigError)
        check_choice(
            self.positional_encoding,
            POSITIONAL_ENCODINGS,
            "model.positional_encoding",
            ModelConfigError,
        )
        if self.positional_encoding != "none" and self.decoder != "transformer":
            raise ModelConfigError(
                f"model.positional_encoding {self.positional_encoding!r} is the transformer "
                f"decoder's; model.decoder is {self.decoder!r}"
            )
        for name in ("hidden", "heads", "layers", "feedforward"):
            if getattr(self, name) < 1:
                raise ModelConfigError(f"model.{name} must be >= 1, got {getattr(self, name)}")
        if self.hidden % self.heads:
            raise ModelConfigError(
                f"model.hidden ({self.hidden}) must be a multiple of model.heads ({self.heads})"
            )
        if not 0.0 <= self.dropout < 1.0:
            raise ModelConfigError(f"model.dropout must lie in [0, 1), got {self.dropout}")


@dataclass(frozen=True)
class ClassifierConfig(Architecture):
    """One edge classifier: an :class:`Architecture` for a problem.

    Parameters
    ----------
    problem
        One of ``FEATURE_DIMS``; fixes the input widths and the class count.
    """

    problem: str

    def __post_init__(self) -> None:
        check_choice(
            self.problem, sorted(FEATURE_DIMS), "no classifier for problem", ModelConfigError
        )
        super().__post_init__()

    @property
    def node_dim(self) -> int:
        """Node feature width D."""
        return FEATURE_DIMS[self.problem][0]

    @property
    def state_dim(self) -> int:
        """State feature width D_st."""
        return FEATURE_DIMS[self.problem][1]

    @property
    def num_classes(self) -> int:
        """Number of intentions C."""
        return len(PROBLEMS[self.problem].class_names)
