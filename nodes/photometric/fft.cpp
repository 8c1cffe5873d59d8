#include "nodes/photometric/fft.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace matgraph::nodes::fft {

namespace {
bool is_pow2(size_t n) {
    return n && !(n & (n - 1));
}
}  // namespace

Plan::Plan(size_t n) : n_(n), pow2_(is_pow2(n)) {
    if (n == 0) n_ = 1, pow2_ = true;
    if (pow2_) {
        twiddle_.resize(std::max<size_t>(n_ / 2, 1));
        for (size_t k = 0; k < twiddle_.size(); ++k)
            twiddle_[k] = std::polar(1.0, -2.0 * std::numbers::pi * double(k) / double(n_));
        stage_twiddle_.assign(n_, cplx(1.0));
        for (size_t half = 1; half < n_; half <<= 1)
            for (size_t j = 0; j < half; ++j)
                stage_twiddle_[half + j] = std::polar(1.0, -std::numbers::pi * double(j) / double(half));
        bitrev_.resize(n_);
        int bits = 0;
        while ((size_t(1) << bits) < n_) ++bits;
        for (size_t i = 0; i < n_; ++i) {
            size_t r = 0;
            for (int b = 0; b < bits; ++b)
                if (i & (size_t(1) << b)) r |= size_t(1) << (bits - 1 - b);
            bitrev_[i] = r;
        }
        return;
    }
    size_t m = 1;
    while (m < 2 * n_ - 1) m <<= 1;
    inner_ = std::make_unique<Plan>(m);
    chirp_.resize(n_);
    // k^2 mod 2n keeps the chirp's phase exact for large k.
    for (size_t k = 0; k < n_; ++k) {
        const size_t k2 = (k * k) % (2 * n_);
        chirp_[k] = std::polar(1.0, -std::numbers::pi * double(k2) / double(n_));
    }
    kernel_hat_.assign(m, cplx(0.0));
    kernel_hat_[0] = std::conj(chirp_[0]);
    for (size_t k = 1; k < n_; ++k) kernel_hat_[k] = kernel_hat_[m - k] = std::conj(chirp_[k]);
    inner_->forward(kernel_hat_.data());
}

Plan::~Plan() = default;

void Plan::radix2(cplx* data) const {
    const size_t n = n_;
    for (size_t i = 0; i < n; ++i)
        if (i < bitrev_[i]) std::swap(data[i], data[bitrev_[i]]);
    double* x = reinterpret_cast<double*>(data);
    // The first two stages need no multiplications: twiddles 1 and -i.
    if (n >= 4) {
        for (size_t s = 0; s < n; s += 4) {
            double* a = x + 2 * s;
            const double r0 = a[0] + a[2], i0 = a[1] + a[3], r1 = a[0] - a[2], i1 = a[1] - a[3];
            const double r2 = a[4] + a[6], i2 = a[5] + a[7], r3 = a[4] - a[6], i3 = a[5] - a[7];
            a[0] = r0 + r2, a[1] = i0 + i2, a[4] = r0 - r2, a[5] = i0 - i2;
            // (r3 + i i3) * (-i) = i3 - i r3
            a[2] = r1 + i3, a[3] = i1 - r3, a[6] = r1 - i3, a[7] = i1 + r3;
        }
    } else if (n == 2) {
        const double r = x[0] - x[2], i = x[1] - x[3];
        x[0] += x[2], x[1] += x[3], x[2] = r, x[3] = i;
        return;
    }
    // Later stages read their twiddles contiguously: stage_twiddle_[half + j] = exp(-2 pi i j / (2 half)).
    const double* tw = reinterpret_cast<const double*>(stage_twiddle_.data());
    for (size_t half = 4; half < n; half <<= 1) {
        const size_t len = 2 * half;
        const double* t = tw + 2 * half;
        for (size_t s = 0; s < n; s += len) {
            double* a = x + 2 * s;
            double* b = a + 2 * half;
            for (size_t j = 0; j < half; ++j) {
                const double wr = t[2 * j], wi = t[2 * j + 1];
                const double br = b[2 * j] * wr - b[2 * j + 1] * wi;
                const double bi = b[2 * j] * wi + b[2 * j + 1] * wr;
                const double ar = a[2 * j], ai = a[2 * j + 1];
                a[2 * j] = ar + br, a[2 * j + 1] = ai + bi;
                b[2 * j] = ar - br, b[2 * j + 1] = ai - bi;
            }
        }
    }
}

void Plan::bluestein(cplx* x) const {
    const size_t m = inner_->size();
    std::vector<cplx> a(m, cplx(0.0));
    for (size_t k = 0; k < n_; ++k) a[k] = x[k] * chirp_[k];
    inner_->forward(a.data());
    for (size_t k = 0; k < m; ++k) a[k] *= kernel_hat_[k];
    inner_->inverse(a.data());
    for (size_t k = 0; k < n_; ++k) x[k] = a[k] * chirp_[k];
}

void Plan::forward(cplx* data) const {
    if (n_ == 1) return;
    if (pow2_)
        radix2(data);
    else
        bluestein(data);
}

void Plan::inverse(cplx* data) const {
    double* x = reinterpret_cast<double*>(data);
    for (size_t i = 0; i < n_; ++i) x[2 * i + 1] = -x[2 * i + 1];
    forward(data);
    const double s = 1.0 / double(n_);
    for (size_t i = 0; i < n_; ++i) x[2 * i] *= s, x[2 * i + 1] *= -s;
}

DctPlan::DctPlan(size_t n) : n_(std::max<size_t>(n, 1)), fft_(n_), shift_(n_) {
    for (size_t k = 0; k < n_; ++k)
        shift_[k] = std::polar(1.0, -std::numbers::pi * double(k) / (2.0 * double(n_)));
}

// Makhoul's algorithm: the even samples in order followed by the odd samples reversed, one FFT, one twiddle.
// Complex products are written out: std::complex's NaN-aware multiply costs more than the FFT here.
void DctPlan::forward2(double* a, double* b, cplx* zc) const {
    const size_t n = n_;
    double* z = reinterpret_cast<double*>(zc);
    for (size_t j = 0; 2 * j < n; ++j) z[2 * j] = a[2 * j], z[2 * j + 1] = b ? b[2 * j] : 0.0;
    for (size_t j = 0; 2 * j + 1 < n; ++j)
        z[2 * (n - 1 - j)] = a[2 * j + 1], z[2 * (n - 1 - j) + 1] = b ? b[2 * j + 1] : 0.0;
    fft_.forward(zc);
    const double* sh = reinterpret_cast<const double*>(shift_.data());
    for (size_t k = 0; k < n; ++k) {
        const size_t m = (n - k) % n;
        const double zr = z[2 * k], zi = z[2 * k + 1], mr = z[2 * m], mi = -z[2 * m + 1];
        // Spectra of the real part (a) and of the imaginary part (b) of the packed signal.
        const double var = 0.5 * (zr + mr), vai = 0.5 * (zi + mi);
        const double vbr = 0.5 * (zi - mi), vbi = -0.5 * (zr - mr);
        const double sr = sh[2 * k], si = sh[2 * k + 1];
        a[k] = var * sr - vai * si;
        if (b) b[k] = vbr * sr - vbi * si;
    }
}

void DctPlan::inverse2(double* a, double* b, cplx* zc) const {
    const size_t n = n_;
    double* z = reinterpret_cast<double*>(zc);
    const double* sh = reinterpret_cast<const double*>(shift_.data());
    for (size_t k = 0; k < n; ++k) {
        const double xa_k = a[k], xa_r = k ? a[n - k] : 0.0;
        const double xb_k = b ? b[k] : 0.0, xb_r = (b && k) ? b[n - k] : 0.0;
        const double sr = sh[2 * k], si = -sh[2 * k + 1];  // conj(shift)
        // va = (xa_k - i xa_r) * s, vb = (xb_k - i xb_r) * s; packed as va + i vb (both Hermitian).
        const double var = xa_k * sr + xa_r * si, vai = xa_k * si - xa_r * sr;
        const double vbr = xb_k * sr + xb_r * si, vbi = xb_k * si - xb_r * sr;
        z[2 * k] = var - vbi;
        z[2 * k + 1] = vai + vbr;
    }
    fft_.inverse(zc);
    for (size_t j = 0; 2 * j < n; ++j) {
        a[2 * j] = z[2 * j];
        if (b) b[2 * j] = z[2 * j + 1];
    }
    for (size_t j = 0; 2 * j + 1 < n; ++j) {
        a[2 * j + 1] = z[2 * (n - 1 - j)];
        if (b) b[2 * j + 1] = z[2 * (n - 1 - j) + 1];
    }
}

void dct2_rows(double* data, size_t rows, size_t cols, bool inverse) {
    const DctPlan plan(cols);
    const size_t pairs = (rows + 1) / 2;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pairs, 4), [&](const tbb::blocked_range<size_t>& r) {
        std::vector<cplx> scratch(cols);
        for (size_t p = r.begin(); p < r.end(); ++p) {
            double* a = data + 2 * p * cols;
            double* b = (2 * p + 1 < rows) ? a + cols : nullptr;
            if (inverse)
                plan.inverse2(a, b, scratch.data());
            else
                plan.forward2(a, b, scratch.data());
        }
    });
}

template <class T>
static void transpose_impl(const T* in, T* out, size_t rows, size_t cols) {
    constexpr size_t B = 32;
    const size_t row_blocks = (rows + B - 1) / B;
    tbb::parallel_for(size_t(0), row_blocks, [&](size_t rb) {
        const size_t r0 = rb * B, r1 = std::min(rows, r0 + B);
        for (size_t c0 = 0; c0 < cols; c0 += B) {
            const size_t c1 = std::min(cols, c0 + B);
            for (size_t r = r0; r < r1; ++r)
                for (size_t c = c0; c < c1; ++c) out[c * rows + r] = in[r * cols + c];
        }
    });
}

void transpose(const double* in, double* out, size_t rows, size_t cols) {
    transpose_impl(in, out, rows, cols);
}
void transpose(const cplx* in, cplx* out, size_t rows, size_t cols) {
    transpose_impl(in, out, rows, cols);
}

void fft_rows(cplx* data, size_t rows, size_t cols, bool inverse) {
    const Plan plan(cols);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, rows, 4), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
            if (inverse)
                plan.inverse(data + i * cols);
            else
                plan.forward(data + i * cols);
        }
    });
}

}  // namespace matgraph::nodes::fft
