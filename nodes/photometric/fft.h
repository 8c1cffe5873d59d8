// matgraph — nodes/photometric/fft.h
// A small FFT (iterative radix-2, Bluestein for other lengths) and the DCT-II / DCT-III built on it, for the
// Poisson solvers of normal integration. Written for this project; double precision throughout.
#pragma once

#include <complex>
#include <cstddef>
#include <memory>
#include <vector>

namespace matgraph::nodes::fft {

using cplx = std::complex<double>;

/// A precomputed plan for complex transforms of one length n >= 1. Const methods are thread-safe.
class Plan {
  public:
    explicit Plan(size_t n);
    ~Plan();
    Plan(const Plan&) = delete;
    Plan& operator=(const Plan&) = delete;

    size_t size() const { return n_; }
    /// In place: X[k] = sum_j x[j] exp(-2 pi i j k / n).
    void forward(cplx* data) const;
    /// In place, the exact inverse of forward() (includes the 1/n).
    void inverse(cplx* data) const;

  private:
    void radix2(cplx* data) const;
    void bluestein(cplx* data) const;

    size_t n_ = 0;
    bool pow2_ = true;
    std::vector<cplx> twiddle_;        // exp(-2 pi i k / n), k < n/2 (radix-2 only)
    std::vector<cplx> stage_twiddle_;  // per stage of half-length h: [h + j] = exp(-i pi j / h)
    std::vector<size_t> bitrev_;       // radix-2 permutation
    std::vector<cplx> chirp_;          // Bluestein: exp(-i pi k^2 / n)
    std::vector<cplx> kernel_hat_;     // Bluestein: FFT of the conjugate chirp, length m
    std::unique_ptr<Plan> inner_;      // Bluestein: the power-of-two plan of length m >= 2n - 1
};

/// A plan for the unnormalised DCT-II of length n, X[k] = sum_j x[j] cos(pi k (2j + 1) / (2n)), and its exact
/// inverse (a scaled DCT-III). Two real rows are transformed by one complex FFT of length n.
class DctPlan {
  public:
    explicit DctPlan(size_t n);
    size_t size() const { return n_; }
    /// DCT-II of two rows a and b (b may be null) in place; `scratch` holds n complex values.
    void forward2(double* a, double* b, cplx* scratch) const;
    /// Inverse of forward2 for two rows of coefficients in place.
    void inverse2(double* a, double* b, cplx* scratch) const;

  private:
    size_t n_;
    Plan fft_;
    std::vector<cplx> shift_;  // exp(-i pi k / (2n))
};

/// Separable transforms of a row-major rows x cols array, parallel over row pairs (TBB); results do not
/// depend on the thread count.
void dct2_rows(double* data, size_t rows, size_t cols, bool inverse);
/// out (cols x rows) = transpose of in (rows x cols), cache-blocked and parallel.
void transpose(const double* in, double* out, size_t rows, size_t cols);
void transpose(const cplx* in, cplx* out, size_t rows, size_t cols);
/// Complex FFT of every row of a rows x cols array, in place, parallel over rows.
void fft_rows(cplx* data, size_t rows, size_t cols, bool inverse);

}  // namespace matgraph::nodes::fft
