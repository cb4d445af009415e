"""Unified sample dataset (paper §4.1): sharded memory-mapped format, writer,
reader, PyTorch ``Dataset``, generation pipeline and command line.

See :mod:`demos_ros.core.dataset.format` for every stored array.
"""
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.format import DatasetFormatError
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.windows import split_scenes, window_starts
from demos_ros.core.dataset.writer import DatasetWriter
from demos_ros.core.record import MotionRecord

__all__ = ["DatasetConfig", "DatasetFormatError", "DatasetReader", "DatasetWriter", "MotionRecord",
           "split_scenes", "window_starts"]
