"""``volvis warmup``: every kernel is compiled for the voxel type asked for, and the conversion
of frames to 8 bits."""

from __future__ import annotations

from volvis.render import MODES, engine

#: Position of the voxel array among a kernel's arguments (image, counts, frame, data, params).
_DATA_ARGUMENT = 3


def _compiled_for(kernel, dtype_name: str) -> bool:
    return any(
        str(signature[_DATA_ARGUMENT].dtype) == dtype_name for signature in kernel.signatures
    )


def test_warmup_compiles_every_kernel_for_the_dtype(volvis):
    result = volvis("warmup", "--dtype", "int8")
    assert result.code == 0, result.err
    assert "rendered 7 warm-up frames" in result.out
    for mode, entry in MODES.items():
        assert _compiled_for(entry.kernel, "int8"), mode
    assert engine._rgba8.signatures, "the 8-bit conversion of frames is compiled too"


def test_warmup_refuses_an_unknown_dtype(volvis):
    result = volvis("warmup", "--dtype", "complex64")
    assert result.code == 2
    assert "complex64" in result.err
