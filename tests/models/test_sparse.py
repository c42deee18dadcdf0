import numpy as np
import pytest
import scipy.sparse as sp
import torch

from flynn.models.sparse import CSRPattern, csr_matmul


def random_pattern(n_rows, n_cols, density, seed):
    matrix = sp.random(n_rows, n_cols, density=density, random_state=seed, format="csr")
    return matrix, CSRPattern.from_scipy(matrix)


@pytest.mark.parametrize(("rows", "cols"), [(12, 12), (9, 15)])
def test_gradients_match_finite_differences_in_float64(rows, cols):
    matrix, pattern = random_pattern(rows, cols, 0.3, 0)
    values = torch.tensor(matrix.data, dtype=torch.float64, requires_grad=True)
    x = torch.randn(cols, 4, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda v, h: csr_matmul(v, h, pattern), (values, x))


def test_forward_and_gradients_equal_a_dense_reference():
    matrix, pattern = random_pattern(30, 30, 0.2, 1)
    values = torch.tensor(matrix.data, dtype=torch.float64, requires_grad=True)
    x = torch.randn(30, 5, dtype=torch.float64, requires_grad=True)
    upstream = torch.randn(30, 5, dtype=torch.float64)
    (csr_matmul(values, x, pattern) * upstream).sum().backward()

    coo = matrix.tocoo()
    order = np.lexsort((coo.col, coo.row))
    rows, cols = torch.tensor(coo.row[order]), torch.tensor(coo.col[order])
    dense_values = values.detach().clone().requires_grad_(True)
    x_dense = x.detach().clone().requires_grad_(True)
    dense = torch.zeros(30, 30, dtype=torch.float64).index_put((rows, cols), dense_values)
    (dense @ x_dense * upstream).sum().backward()
    torch.testing.assert_close(values.grad, dense_values.grad)
    torch.testing.assert_close(x.grad, x_dense.grad)


def test_transposed_values_follow_the_transposed_pattern():
    matrix, pattern = random_pattern(7, 11, 0.4, 2)
    values = torch.tensor(matrix.data)
    np.testing.assert_allclose(pattern.transposed(values).to_dense().numpy(), matrix.T.toarray())
    assert pattern.nnz == matrix.nnz and pattern.shape == (7, 11)


@pytest.mark.parametrize("width", [1, 8, 9, 64])
def test_blocked_product_is_bitwise_the_whole_one(width):
    from flynn.models import sparse

    rng = np.random.default_rng(3)
    matrix = sp.random(300, 300, density=0.05, random_state=4, dtype=np.float32).tocsr()
    pattern = sparse.CSRPattern.from_scipy(matrix)
    values = torch.as_tensor(matrix.data)
    csr = pattern.matrix(values)
    x = torch.as_tensor(rng.standard_normal((300, width), dtype=np.float32))
    bias = torch.as_tensor(rng.standard_normal((300, 1), dtype=np.float32)).expand(-1, width)
    assert torch.equal(sparse.spmm(csr, x), csr @ x)
    assert torch.equal(sparse.spmm(csr, x, bias), torch.addmm(bias, csr, x))
    assert torch.equal(sparse.spmm(pattern.transposed(values), x), pattern.transposed(values) @ x)
