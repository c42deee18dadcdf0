"""Sparse recurrent weights with trainable values on a fixed pattern.

Built-in autograd through a sparse matrix with trainable values materialises a dense n x n
gradient (139,255^2 floats at full size). This Function keeps everything O(nnz * batch):

* forward:        Y = W X                      (CSR x dense)
* input gradient: dX = W^T dY                  (the transposed CSR, built once)
* value gradient: dW[k] = sum_b dY[r_k, b] X[c_k, b]  (sampled dense-dense product on W's
  pattern, ``torch.sparse.sampled_addmm``)

Shapes: values (nnz,), X (n_cols, B), Y (n_rows, B). Works on CPU and CUDA.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import torch

# CSR tensors are "beta" in torch; the operations used here (mm, sampled_addmm) are stable.
warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta")

# Columns of X per CSR product on the CPU. Each CSR row gathers the rows of X its columns
# name; for a random-looking wiring those rows lie all over X, and a narrow block of X stays
# in cache where the whole does not (139,255 x 64 floats are 36 MB). Measured on the
# full-size synthetic fly (5.3 M edges, one thread, docs/paper-scale.md). Every
# output column is the same dot products in the same order either way, so the result is
# bitwise the same (tested).
CPU_COLUMN_BLOCK = 8


def spmm(matrix: torch.Tensor, x: torch.Tensor, bias: torch.Tensor | None = None) -> torch.Tensor:
    """``matrix @ x`` (+ ``bias``, as addmm) for a CSR ``matrix`` (R, C) and dense x (C, B);
    on the CPU in blocks of CPU_COLUMN_BLOCK columns of x. Returns (R, B)."""
    width = x.shape[1]
    if x.device.type != "cpu" or width <= CPU_COLUMN_BLOCK:
        return matrix @ x if bias is None else torch.addmm(bias, matrix, x)
    blocks = []
    for start in range(0, width, CPU_COLUMN_BLOCK):
        part = x[:, start : start + CPU_COLUMN_BLOCK].contiguous()
        if bias is None:
            blocks.append(matrix @ part)
        else:
            blocks.append(torch.addmm(bias[:, start : start + CPU_COLUMN_BLOCK], matrix, part))
    return torch.cat(blocks, dim=1)


@dataclass(frozen=True)
class CSRPattern:
    """A fixed sparsity pattern and its transpose (index tensors on one device)."""

    shape: tuple[int, int]
    crow: torch.Tensor  # (rows + 1,) int32 (int64 beyond 2^31 entries)
    col: torch.Tensor  # (nnz,)
    crow_t: torch.Tensor  # (cols + 1,) of the transpose
    col_t: torch.Tensor  # (nnz,)
    to_transposed: torch.Tensor  # (nnz,): values[to_transposed] are the transpose's values

    @classmethod
    def from_scipy(cls, matrix: sp.spmatrix, device: torch.device | str = "cpu") -> CSRPattern:
        csr = sp.csr_matrix(matrix)
        csr.sort_indices()
        order = sp.csr_matrix(
            (np.arange(csr.nnz, dtype=np.float64) + 1, csr.indices, csr.indptr), shape=csr.shape
        )
        transposed = order.T.tocsr()
        transposed.sort_indices()
        to_t = transposed.data.astype(np.int64) - 1

        # int32 indices where they fit: torch's CPU CSR kernels run ~1.7x faster with them.
        index_type = np.int32 if max(csr.nnz, *csr.shape) < 2**31 - 1 else np.int64

        def tensor(a: np.ndarray, dtype=index_type) -> torch.Tensor:
            return torch.as_tensor(a.astype(dtype), device=device)

        return cls(
            shape=(int(csr.shape[0]), int(csr.shape[1])),
            crow=tensor(csr.indptr),
            col=tensor(csr.indices),
            crow_t=tensor(transposed.indptr),
            col_t=tensor(transposed.indices),
            to_transposed=tensor(to_t, np.int64),
        )

    @property
    def nnz(self) -> int:
        return int(self.col.numel())

    def to(self, device: torch.device | str) -> CSRPattern:
        return CSRPattern(
            self.shape,
            *(
                t.to(device)
                for t in (self.crow, self.col, self.crow_t, self.col_t, self.to_transposed)
            ),
        )

    def matrix(self, values: torch.Tensor) -> torch.Tensor:
        return torch.sparse_csr_tensor(
            self.crow, self.col, values, size=self.shape, check_invariants=False
        )

    def transposed(self, values: torch.Tensor) -> torch.Tensor:
        rows, cols = self.shape
        return torch.sparse_csr_tensor(
            self.crow_t,
            self.col_t,
            values[self.to_transposed],
            size=(cols, rows),
            check_invariants=False,
        )


class _CSRMatmul(torch.autograd.Function):
    @staticmethod
    def forward(ctx, values: torch.Tensor, x: torch.Tensor, pattern: CSRPattern) -> torch.Tensor:
        ctx.pattern = pattern
        ctx.save_for_backward(values, x)
        return spmm(pattern.matrix(values), x)

    @staticmethod
    def backward(ctx, grad_y: torch.Tensor):
        values, x = ctx.saved_tensors
        pattern: CSRPattern = ctx.pattern
        grad_values = grad_x = None
        grad_y = grad_y.contiguous()
        if ctx.needs_input_grad[1]:
            grad_x = spmm(pattern.transposed(values), grad_y)
        if ctx.needs_input_grad[0]:
            sampled = torch.sparse.sampled_addmm(
                pattern.matrix(values.detach()), grad_y, x.t().contiguous(), beta=0.0
            )
            grad_values = sampled.values()
        return grad_values, grad_x, None


def csr_matmul(values: torch.Tensor, x: torch.Tensor, pattern: CSRPattern) -> torch.Tensor:
    """W @ x for W = (pattern, values); values (nnz,), x (n_cols, B) -> (n_rows, B)."""
    return _CSRMatmul.apply(values, x, pattern)
