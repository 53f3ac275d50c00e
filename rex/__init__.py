"""rex: explain vehicle routes with edge intentions and counterfactual routes."""

__version__ = "0.1.0"
