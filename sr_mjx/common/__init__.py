"""Shared helpers with no pipeline knowledge: the exception family (``errors``), on-disk caches
(``cache``), pose conventions (``poses``), crash-safe JSONL (``jsonl``), PNG heat maps
(``plotting``) and the quiet MJX import (``mjx``). Every other subpackage may import these; they
import nothing of sr_mjx but each other."""
