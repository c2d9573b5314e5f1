"""The paper's pipeline: DVS input -> DNFs -> relational gate -> classifier -> circuits -> NSM -> actor."""
from neurojax.paper.wiring import Pipeline, build_pipeline, load_config
from neurojax.paper.config import PipelineConfig

__all__ = ["Pipeline", "PipelineConfig", "build_pipeline", "load_config"]
