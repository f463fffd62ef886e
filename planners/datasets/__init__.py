"""Real pedestrian data sets (ETH / UCY) as recordings of agents entering and leaving."""

from planners.datasets.eth_ucy import (
    NOMINAL_DT,
    Recording,
    Track,
    Window,
    WindowBraid,
    default_data_dir,
    load_eth_ucy,
    window_braids,
)

__all__ = [
    "NOMINAL_DT",
    "Recording",
    "Track",
    "Window",
    "WindowBraid",
    "default_data_dir",
    "load_eth_ucy",
    "window_braids",
]
