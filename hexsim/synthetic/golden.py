"""The golden artefact the fuzzer mutates (:class:`Golden`): the current schema's golden file
(``tests/data/golden_v<major>.<minor>.h5`` in the source tree) with where its chunks,
attributes, datasets and groups are."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py

from hexrun.artefact.schema import SCHEMA_VERSION

REPO = Path(__file__).resolve().parents[2]  # the source tree: the golden files are in tests/data
GOLDEN = REPO / "tests" / "data" / f"golden_v{SCHEMA_VERSION}.h5"


@dataclass(frozen=True)
class Golden:
    """The file to mutate and where things are in it.

    Attributes:
        data: the file's bytes.
        chunks: (dataset, byte offset, stored bytes) of every stored chunk.
        attributes: (object path, attribute name) of every attribute.
        datasets: dataset paths. groups: group paths (without "/").
    """

    data: bytes
    chunks: tuple[tuple[str, int, int], ...]
    attributes: tuple[tuple[str, str], ...]
    datasets: tuple[str, ...]
    groups: tuple[str, ...]

    @classmethod
    def read(cls, path: Path = GOLDEN) -> Golden:
        chunks: list[tuple[str, int, int]] = []
        datasets: list[str] = []
        groups: list[str] = []
        with h5py.File(path, "r") as f:
            attributes = [("/", name) for name in f.attrs]

            def visit(name: str, obj: Any) -> None:
                attributes.extend((name, a) for a in obj.attrs)
                if isinstance(obj, h5py.Dataset):
                    datasets.append(name)
                    if obj.chunks is None:
                        offset = obj.id.get_offset()
                        if offset is not None:
                            chunks.append((name, offset, obj.id.get_storage_size()))
                    else:
                        for i in range(obj.id.get_num_chunks()):
                            info = obj.id.get_chunk_info(i)
                            chunks.append((name, info.byte_offset, info.size))
                else:
                    groups.append(name)

            f.visititems(visit)
        return cls(path.read_bytes(), tuple(sorted(chunks, key=lambda c: c[1])),
                   tuple(attributes), tuple(datasets), tuple(groups))

    def metadata_spans(self) -> list[tuple[int, int]]:
        """(start, stop) byte ranges outside every chunk: headers, heaps, B-trees."""
        spans, at = [], 0
        for _, offset, size in self.chunks:
            if offset > at:
                spans.append((at, offset))
            at = max(at, offset + size)
        if at < len(self.data):
            spans.append((at, len(self.data)))
        return spans
