"""The edge classifier: node encoder -> edge encoder -> causal decoder -> intention logits.

Follows the paper's EC, as the reference code builds it, with the reference's known defects fixed:
the decoder is causal by construction (fused attention with ``is_causal``;
the reference passed only the ``is_causal`` hint to ``nn.TransformerEncoder``,
which newer torch rejects in training and ignores in evaluation), LayerNorms start at weight 1 / bias 0, and the graph is encoded
once per instance. The edge encoder projects the state to H before the
concatenation, as the reference code does (the paper's eq. 3 concatenates the
raw state); this keeps the reference's parameter counts.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from rex.model.config import ClassifierConfig
from rex.model.inputs import RouteBatch


def _transformer(config: ClassifierConfig) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(
        d_model=config.hidden,
        nhead=config.heads,
        dim_feedforward=config.feedforward,
        dropout=config.dropout,
        activation="relu",
        batch_first=True,
        norm_first=False,  # post-LN, as the paper's model
    )
    return nn.TransformerEncoder(layer, config.layers, enable_nested_tensor=False)


def _encoder_layer(
    layer: nn.TransformerEncoderLayer,
    x: torch.Tensor,
    *,
    causal: bool = False,
    padding: torch.Tensor | None = None,
) -> torch.Tensor:
    """``layer(x)`` (post-LN, ReLU) computed with one fused attention call.

    The same arithmetic as ``nn.TransformerEncoderLayer`` on the same
    parameters, but causality is ``is_causal`` (no mask tensor to build, fill
    and broadcast over heads) and q, k, v come from one projection: less work per
    training step on CPU (``bench/train.py`` measures it).
    """
    attention = layer.self_attn
    b, t, h = x.shape
    heads = attention.num_heads
    qkv = F.linear(x, attention.in_proj_weight, attention.in_proj_bias)
    q, k, v = _split_heads(qkv, heads)
    mask = None if padding is None else ~padding[:, None, None, :]
    dropout = attention.dropout if layer.training else 0.0
    out = _attention(q, k, v, mask, dropout, causal)
    x = layer.norm1(x + layer.dropout1(attention.out_proj(out.transpose(1, 2).reshape(b, t, h))))
    return layer.norm2(x + layer.dropout2(layer.linear2(layer.dropout(F.relu(layer.linear1(x))))))


def _split_heads(qkv: torch.Tensor, heads: int) -> tuple[torch.Tensor, ...]:
    """q, k, v ``(B, heads, T, H / heads)`` from the fused projection ``(B, T, 3H)``."""
    b, t, width = qkv.shape
    return qkv.view(b, t, 3, heads, width // (3 * heads)).permute(2, 0, 3, 1, 4).unbind(0)


def _attention(q, k, v, mask, dropout: float, causal: bool) -> torch.Tensor:
    """Fused attention; on CPU in fp32 even under bf16 autocast.

    torch's CPU flash kernel is far slower in bf16 than in fp32 for sequences this
    short (tens of nodes, 16-wide heads), backward most of all, so bf16-mixed
    training would lose to fp32; with attention in fp32 and the linear layers in
    bf16 (AMX) it wins (``bench/train.py`` measures both).
    """
    if q.dtype == torch.bfloat16 and q.device.type == "cpu":
        with torch.autocast("cpu", enabled=False):
            out = F.scaled_dot_product_attention(
                q.float(), k.float(), v.float(), attn_mask=mask, dropout_p=dropout, is_causal=causal
            )
        return out.to(torch.bfloat16)
    return F.scaled_dot_product_attention(
        q, k, v, attn_mask=mask, dropout_p=dropout, is_causal=causal
    )


def sinusoidal_positions(steps: int, width: int, device=None) -> torch.Tensor:
    """``(steps, width)`` sinusoidal encodings of positions 0..steps-1 (base 10000).

    Width ``2i`` holds ``sin(t / 10000^(2i / width))``, width ``2i + 1`` the cosine,
    as in the reference code's decoder (no cap at 100 steps here).
    """
    position = torch.arange(steps, dtype=torch.float32, device=device)[:, None]
    rates = torch.exp(
        torch.arange(0, width, 2, dtype=torch.float32, device=device) * (-math.log(10000.0) / width)
    )
    out = torch.zeros(steps, width, device=device)
    out[:, 0::2] = torch.sin(position * rates)
    out[:, 1::2] = torch.cos(position * rates[: width // 2])
    return out


def _mlp(width: int, layers: int, *, relu_after_last: bool) -> nn.Sequential:
    modules: list[nn.Module] = []
    for i in range(layers):
        modules.append(nn.Linear(width, width))
        if relu_after_last or i < layers - 1:
            modules.append(nn.ReLU())
    return nn.Sequential(*modules)


class EdgeClassifier(nn.Module):
    """Classify the intention of every edge of a batch of routes.

    Parameters
    ----------
    config
        Architecture and problem (input widths, classes).

    Notes
    -----
    ``forward`` returns logits of shape ``(B, T_max, C)``; padded steps hold
    values that no loss or metric reads. The decoder attends only to earlier
    steps of the same route, so a step's output never depends on padding.
    """

    def __init__(self, config: ClassifierConfig) -> None:
        super().__init__()
        self.config = config
        h = config.hidden
        self.depot_projection = nn.Linear(2, h)  # the depot has coordinates only
        self.node_projection = nn.Linear(config.node_dim, h)
        if config.node_encoder == "transformer":
            self.node_encoder = _transformer(config)
        else:
            self.node_encoder = _mlp(h, config.encoder_mlp_layers, relu_after_last=False)
        self.embedding_dropout = nn.Dropout(config.dropout)
        self.state_projection = nn.Linear(config.state_dim, h)
        self.edge_projection = nn.Linear(3 * h, h)
        if config.decoder == "transformer":
            self.decoder = _transformer(config)
            self.head = nn.Linear(h, config.num_classes)
        else:
            self.decoder = None
            self.head = nn.Sequential(
                *(
                    m
                    for _ in range(config.decoder_mlp_layers)
                    for m in (nn.Dropout(config.dropout), nn.Linear(h, h), nn.ReLU())
                ),
                nn.Dropout(config.dropout),
                nn.Linear(h, config.num_classes),
            )
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """U(-1/sqrt(d), 1/sqrt(d)) with d the input width (paper); LayerNorm 1 / 0."""
        for module in self.modules():
            if isinstance(module, nn.LayerNorm):
                nn.init.ones_(module.weight)
                nn.init.zeros_(module.bias)
            elif isinstance(module, nn.Linear):
                bound = 1.0 / math.sqrt(module.in_features)
                nn.init.uniform_(module.weight, -bound, bound)
                nn.init.uniform_(module.bias, -bound, bound)
            elif isinstance(module, nn.MultiheadAttention):
                bound = 1.0 / math.sqrt(module.embed_dim)
                nn.init.uniform_(module.in_proj_weight, -bound, bound)
                nn.init.uniform_(module.in_proj_bias, -bound, bound)

    def encode_nodes(self, graphs: torch.Tensor, node_mask: torch.Tensor) -> torch.Tensor:
        """Node embeddings ``(G, n, H)``; node 0 of every graph is the depot."""
        depot = self.depot_projection(graphs[:, :1, :2])
        customers = self.node_projection(graphs[:, 1:])
        embedded = torch.cat([depot, customers], dim=1)
        if self.config.node_encoder == "transformer":
            # mask padded nodes only when there are any
            padding = None if bool(node_mask.all()) else ~node_mask
            for layer in self.node_encoder.layers:
                embedded = _encoder_layer(layer, embedded, padding=padding)
            return embedded
        return self.node_encoder(embedded)

    def forward(self, batch: RouteBatch) -> torch.Tensor:
        """Logits ``(B, T_max, C)`` for every step of every route in ``batch``."""
        nodes = self.embedding_dropout(self.encode_nodes(batch.graphs, batch.node_mask))
        g, n, h = nodes.shape
        flat = nodes.reshape(g * n, h)
        offset = (batch.route_graph * n)[:, None]
        tail = flat[batch.tails + offset]
        head = flat[batch.heads + offset]
        state = self.state_projection(batch.states)
        edges = self.edge_projection(torch.cat([tail, head, state], dim=-1))
        if self.decoder is not None:
            if self.config.positional_encoding == "sincos":
                positions = sinusoidal_positions(edges.shape[1], edges.shape[2], edges.device)
                edges = self.embedding_dropout(edges + positions.to(edges.dtype))
            causal = self.config.decoder_causal  # causal: step t attends to steps <= t only
            padding = None if causal or bool(batch.step_mask.all()) else ~batch.step_mask
            for layer in self.decoder.layers:
                edges = _encoder_layer(layer, edges, causal=causal, padding=padding)
        return self.head(edges)

    def parameter_count(self) -> int:
        """Trainable parameters."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)


def check_fits(model: EdgeClassifier, problem: str) -> None:
    """Refuse to classify ``problem``'s routes with a classifier trained on another problem
    (its inputs have other widths), naming both; every caller of a classifier checks this.

    Raises
    ------
    RexError
        When ``model`` was trained on a problem other than ``problem``.
    """
    from rex.errors import RexError

    if model.config.problem != problem:
        raise RexError(
            f"the classifier was trained on {model.config.problem}, the routes are "
            f"{problem}: use a {problem} classifier or an annotator"
        )


def weights_digest(state_dict: dict) -> str:
    """sha256 of a state dict's tensors (names, dtypes, shapes, bytes), in key order."""
    import hashlib

    digest = hashlib.sha256()
    for name in sorted(state_dict):
        tensor = state_dict[name].detach().cpu().contiguous()
        digest.update(f"{name}:{tensor.dtype}:{tuple(tensor.shape)}".encode())
        digest.update(
            tensor.reshape(-1).view(torch.uint8).numpy().tobytes() if tensor.numel() else b""
        )
    return digest.hexdigest()


def save_classifier(model: EdgeClassifier, path, *, trained_customers: int | None = None) -> None:
    """Write ``model`` as a plain torch file (config + weights), atomically.

    ``trained_customers``: the N of the routes it was trained on (default: the model's own
    ``trained_customers``, set by :func:`load_classifier`), so that an explanation can say
    when it reads routes larger than that.
    """
    from dataclasses import asdict
    from pathlib import Path

    from rex.atomic import atomic_file

    state = model.state_dict()
    saved = {"config": asdict(model.config), "state_dict": state, "digest": weights_digest(state)}
    trained = trained_customers or getattr(model, "trained_customers", None)
    if trained is not None:
        saved["trained_customers"] = int(trained)
    # the digest lets load_classifier refuse weights altered on disk (a flipped byte inside a
    # tensor still loads and would be scored silently)
    with atomic_file(Path(path), "wb") as handle:
        torch.save(saved, handle)


def load_classifier(path, map_location="cpu") -> EdgeClassifier:
    """An :class:`EdgeClassifier` from :func:`save_classifier`'s file, in eval mode.

    ``path`` may also name a classifier shipped with the repository
    (``"tsptw20/ec_ce"``, :mod:`rex.model.shipped`) when no such file exists.
    Weights saved in half precision are loaded into the float32 model. The model's
    ``trained_customers`` is the N of its training routes where the file records it.
    """
    import pickle
    from pathlib import Path

    from rex.errors import RexError

    if not Path(path).exists() and not str(path).endswith(".pt"):
        from rex.model.shipped import shipped_dir

        path = shipped_dir(str(path)) / "classifier.pt"
    try:
        saved = torch.load(path, map_location=map_location, weights_only=True)
        recorded = saved.get("digest")  # files saved before digests were recorded have none
        if recorded is not None and recorded != weights_digest(saved["state_dict"]):
            raise RexError(
                f"cannot load a classifier from {str(path)!r}: its weights do not match the "
                "digest saved with them (the file was altered or damaged)"
            )
        model = EdgeClassifier(ClassifierConfig(**saved["config"]))
        model.load_state_dict(saved["state_dict"])
        # files saved before it was recorded do not say: None
        model.trained_customers = saved.get("trained_customers")
    except (OSError, KeyError, RuntimeError, TypeError, ValueError, EOFError) as exc:
        raise RexError(f"cannot load a classifier from {str(path)!r}: {exc}") from None
    except pickle.UnpicklingError:  # not a torch file, or a damaged one
        raise RexError(
            f"cannot load a classifier from {str(path)!r}: not a rex classifier file (damaged?)"
        ) from None
    return model.eval()
