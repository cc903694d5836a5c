"""The project finds a working libLLVM for Dr.Jit on its own."""

from __future__ import annotations

from piprl.radio.llvm import ensure_drjit_llvm


def test_finds_llvm_when_unset(monkeypatch):
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    path = ensure_drjit_llvm()
    assert ("LLVM" in path and ".so.19" in path) or int(path.rsplit(".so.", 1)[1].split(".")[0]) >= 19


def test_respects_the_users_choice(monkeypatch):
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", "/opt/llvm/libLLVM.so.20")
    assert ensure_drjit_llvm() == "/opt/llvm/libLLVM.so.20"
