#include "nodes/photometric/photometric_stereo.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <sstream>

#include <OpenColorIO/OpenColorIO.h>
#include <OpenImageIO/imageio.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <nlohmann/json.hpp>

#include "core/color.h"
#include "core/json_strict.h"
#include "core/read_file.h"
#include "nodes/common.h"
#include "render/image_file.h"

namespace OCIO = OCIO_NAMESPACE;

namespace matgraph::nodes {

namespace {

constexpr int kMaxLights = 32;
constexpr int kMaxTabulated = 12;  // 2^12 subsets of precomputed pseudo-inverses: 590 KB

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower((unsigned char)c));
    return s;
}

std::string fmt_number(double v) {
    if (!std::isfinite(v)) return "infinite";
    std::ostringstream os;
    os.precision(4);
    os << v;
    return os.str();
}

// Eigenvalues of a symmetric 3x3 matrix (trigonometric method), ascending.
void sym3_eigenvalues(const double a[3][3], double ev[3]) {
    const double p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    const double tr = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    const double p2 = (a[0][0] - tr) * (a[0][0] - tr) + (a[1][1] - tr) * (a[1][1] - tr) +
                      (a[2][2] - tr) * (a[2][2] - tr) + 2.0 * p1;
    if (p2 <= 1e-300) {
        ev[0] = ev[1] = ev[2] = tr;
        return;
    }
    const double p = std::sqrt(p2 / 6.0);
    double b[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) b[i][j] = (a[i][j] - (i == j ? tr : 0.0)) / p;
    const double det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) -
                       b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0]) +
                       b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    const double r = std::clamp(det / 2.0, -1.0, 1.0);
    const double phi = std::acos(r) / 3.0;
    const double e_hi = tr + 2.0 * p * std::cos(phi);
    const double e_lo = tr + 2.0 * p * std::cos(phi + 2.0 * std::numbers::pi / 3.0);
    ev[0] = e_lo;
    ev[1] = 3.0 * tr - e_hi - e_lo;
    ev[2] = e_hi;
}

// The least-squares solve for one subset of lights: b = pinv * g with pinv = (S^T S)^-1 S^T.
struct SubsetSolver {
    double condition = std::numeric_limits<double>::infinity();
    bool ok = false;
};

SubsetSolver solve_subset(uint32_t mask, const std::vector<Vector3>& dirs, double max_condition, float* pinv,
                          int stride) {
    SubsetSolver s;
    if (std::popcount(mask) < 3) return s;
    double a[3][3] = {};
    for (size_t k = 0; k < dirs.size(); ++k) {
        if (!(mask >> k & 1u)) continue;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) a[i][j] += double(dirs[k][i]) * double(dirs[k][j]);
    }
    double ev[3];
    sym3_eigenvalues(a, ev);
    s.condition = ev[0] > ev[2] * 1e-14 ? std::sqrt(ev[2] / ev[0]) : std::numeric_limits<double>::infinity();
    if (!(s.condition <= max_condition)) return s;
    const double c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1], c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2],
                 c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    const double det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    if (!(std::abs(det) > 0.0)) return s;
    double inv[3][3] = {{c00, a[0][2] * a[2][1] - a[0][1] * a[2][2], a[0][1] * a[1][2] - a[0][2] * a[1][1]},
                        {c01, a[0][0] * a[2][2] - a[0][2] * a[2][0], a[0][2] * a[1][0] - a[0][0] * a[1][2]},
                        {c02, a[0][1] * a[2][0] - a[0][0] * a[2][1], a[0][0] * a[1][1] - a[0][1] * a[1][0]}};
    for (auto& row : inv)
        for (double& v : row) v /= det;
    for (int i = 0; i < 3; ++i)
        for (size_t k = 0; k < dirs.size(); ++k) {
            double v = 0.0;
            if (mask >> k & 1u)
                for (int j = 0; j < 3; ++j) v += inv[i][j] * double(dirs[k][j]);
            pinv[i * stride + int(k)] = float(v);
        }
    s.ok = true;
    return s;
}

// Every subset's pseudo-inverse for small light counts; computed per pixel beyond that.
class SubsetTable {
  public:
    SubsetTable(const std::vector<Vector3>& dirs, double max_condition)
        : dirs_(dirs), n_(int(dirs.size())), max_condition_(max_condition) {
        if (n_ > kMaxTabulated) return;
        const size_t count = size_t(1) << n_;
        ok_.assign(count, 0);
        pinv_.assign(count * 3 * size_t(n_), 0.f);
        tbb::parallel_for(size_t(0), count, [&](size_t m) {
            ok_[m] = solve_subset(uint32_t(m), dirs_, max_condition_, &pinv_[m * 3 * n_], n_).ok;
        });
    }
    /// The pseudo-inverse (3 x n, row stride n) of subset `mask`, or nullptr when it is unusable.
    const float* get(uint32_t mask, float* scratch) const {
        if (n_ <= kMaxTabulated) return ok_[mask] ? &pinv_[size_t(mask) * 3 * n_] : nullptr;
        return solve_subset(mask, dirs_, max_condition_, scratch, n_).ok ? scratch : nullptr;
    }

  private:
    std::vector<Vector3> dirs_;
    int n_;
    double max_condition_;
    std::vector<unsigned char> ok_;
    std::vector<float> pinv_;
};

// Read-only access to an image's float pixels without a copy where the buffer already is float.
struct PixelView {
    std::vector<float> copy;
    const float* data = nullptr;
    explicit PixelView(const OIIO::ImageBuf& img) {
        const auto& spec = img.spec();
        if (img.localpixels() && spec.format == OIIO::TypeDesc::FLOAT &&
            img.pixel_stride() == OIIO::stride_t(sizeof(float)) * spec.nchannels &&
            img.scanline_stride() == img.pixel_stride() * spec.width) {
            data = static_cast<const float*>(img.localpixels());
        } else {
            copy = read_pixels(img);
            data = copy.data();
        }
    }
};

bool apply_ocio(const OCIO::ConstProcessorRcPtr& proc, OIIO::ImageBuf& img) {
    const auto& spec = img.spec();
    const int nc = spec.nchannels;
    std::vector<float> px = read_pixels(img);
    const size_t n = size_t(spec.width) * spec.height;
    std::vector<float> rgb(n * 3);
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = px[i * nc + std::min(c, nc - 1)];
    OCIO::PackedImageDesc desc(rgb.data(), long(n), 1, 3);
    proc->getDefaultCPUProcessor()->apply(desc);
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < std::min(nc, 3); ++c) px[i * nc + c] = rgb[i * 3 + c];
    img.set_pixels(img.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return true;
}

}  // namespace

bool is_nonlinear_colorspace(const std::string& name) {
    const std::string s = lower(name);
    if (s.empty()) return false;
    return s.find("srgb") != std::string::npos || s.find("rec709") != std::string::npos ||
           s.rfind("gamma", 0) == 0 || s.rfind("g22", 0) == 0 || s.rfind("g18", 0) == 0 ||
           s.find("texture") != std::string::npos;
}

double light_condition_number(const std::vector<Vector3>& directions) {
    std::vector<Vector3> unit;
    for (const auto& d : directions) {
        const double l = std::sqrt(double(d[0]) * d[0] + double(d[1]) * d[1] + double(d[2]) * d[2]);
        if (l > 0.0) unit.push_back({float(d[0] / l), float(d[1] / l), float(d[2] / l)});
    }
    if (unit.size() < 3) return std::numeric_limits<double>::infinity();
    double a[3][3] = {};
    for (const auto& d : unit)
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) a[i][j] += double(d[i]) * double(d[j]);
    double ev[3];
    sym3_eigenvalues(a, ev);
    return ev[0] > ev[2] * 1e-14 ? std::sqrt(ev[2] / ev[0]) : std::numeric_limits<double>::infinity();
}

bool read_lights_file(const std::filesystem::path& file, std::vector<PhotometricLight>& lights,
                      std::string& error) {
    const std::string where = "lights file '" + file.string() + "'";
    std::string text, why;
    if (!core::read_file_text(file, text, why)) return error = "lights file " + why, false;
    nlohmann::json j;
    if (!core::parse_json_strict(text, j, why))  // duplicate keys are errors, with line and column
        return error = where + ": not valid JSON (" + why + ")", false;
    if (!j.is_object() || !j.contains("images") || !j["images"].is_array())
        return error = where + ": expected an object with an array \"images\"", false;
    // Bounded before any photo is opened: the solver takes at most kMaxLights.
    if (j["images"].size() > size_t(kMaxLights))
        return error = where + ": " + std::to_string(j["images"].size()) + " images, at most " +
                       std::to_string(kMaxLights),
               false;
    lights.clear();
    const auto base = file.parent_path();
    for (size_t i = 0; i < j["images"].size(); ++i) {
        const auto& e = j["images"][i];
        const std::string entry = where + ", images[" + std::to_string(i) + "]";
        if (!e.is_object()) return error = entry + ": expected an object", false;
        PhotometricLight l;
        if (!e.contains("file") || !e["file"].is_string() || e["file"].get<std::string>().empty())
            return error = entry + ": missing string \"file\"", false;
        const std::filesystem::path f = e["file"].get<std::string>();
        l.file = f.is_absolute() ? f : base / f;
        if (!e.contains("direction") || !e["direction"].is_array() || e["direction"].size() != 3)
            return error = entry + ": \"direction\" must be an array of 3 numbers", false;
        for (int c = 0; c < 3; ++c) {
            if (!e["direction"][c].is_number())
                return error = entry + ": \"direction\" must be an array of 3 numbers", false;
            l.direction[c] = e["direction"][c].get<float>();
        }
        if (e.contains("intensity")) {
            if (!e["intensity"].is_number()) return error = entry + ": \"intensity\" must be a number", false;
            l.intensity = e["intensity"].get<float>();
        }
        if (e.contains("colorspace")) {
            if (!e["colorspace"].is_string())
                return error = entry + ": \"colorspace\" must be a string", false;
            l.colorspace = e["colorspace"].get<std::string>();
        }
        lights.push_back(std::move(l));
    }
    return true;
}

bool load_linear_photo(const std::filesystem::path& file, const std::string& colorspace, OIIO::ImageBuf& out,
                       std::string& error) {
    if (!render::check_image_file(file, error)) return (error = "photo " + error), false;
    OIIO::ImageBuf in(file.string());
    if (!in.read(0, 0, true, OIIO::TypeDesc::FLOAT))
        return error =
                   "photo '" + file.string() + "': " + (in.has_error() ? in.geterror() : "cannot be read"),
               false;
    std::string cs =
        colorspace.empty() ? std::string(in.spec().get_string_attribute("oiio:ColorSpace")) : colorspace;
    if (cs.empty() || lower(cs) == "unknown") {
        // Untagged integer images are painted / photographed colour: sRGB (SPEC 1).
        const auto native = in.nativespec().format;
        cs = native.is_floating_point() ? "linear" : "sRGB";
    }
    out = to_float(in);
    if (is_nonlinear_colorspace(cs)) {
        try {
            // Without $OCIO the built-in transforms below need no config; the raw one stays quiet.
            const char* env = std::getenv("OCIO");
            OCIO::ConstConfigRcPtr config =
                (env && *env) ? OCIO::GetCurrentConfig() : OCIO::ConstConfigRcPtr(OCIO::Config::CreateRaw());
            OCIO::ConstProcessorRcPtr proc;
            const std::string l = lower(cs);
            if (l.find("srgb") != std::string::npos || l.find("texture") != std::string::npos ||
                l.find("rec709") != std::string::npos) {
                // sRGB and Rec.709 decode curves: a power law with a linear toe.
                auto t = OCIO::ExponentWithLinearTransform::Create();
                const bool srgb = l.find("rec709") == std::string::npos;
                const double g = srgb ? 2.4 : 1.0 / 0.45, o = srgb ? 0.055 : 0.099;
                t->setGamma({g, g, g, 1.0});
                t->setOffset({o, o, o, 0.0});
                proc = config->getProcessor(t);
            } else if (config->getColorSpace(cs.c_str())) {
                proc = config->getProcessor(cs.c_str(), OCIO::ROLE_SCENE_LINEAR);
            } else {
                double g = 2.2;
                if (l.rfind("gamma", 0) == 0) g = std::atof(l.c_str() + 5);
                if (l.rfind("g22", 0) == 0) g = 2.2;
                if (l.rfind("g18", 0) == 0) g = 1.8;
                if (!(g > 0.1 && g < 10.0))
                    return error = "photo '" + file.string() + "': unknown colour space '" + cs + "'", false;
                auto t = OCIO::ExponentTransform::Create();
                t->setValue({g, g, g, 1.0});
                proc = config->getProcessor(t);
            }
            apply_ocio(proc, out);
        } catch (const std::exception& e) {
            return error = "photo '" + file.string() + "': OpenColorIO conversion from '" + cs +
                           "' failed: " + e.what(),
                   false;
        }
    }
    out.specmod().attribute("oiio:ColorSpace", "linear");
    return true;
}

bool photometric_stereo(const std::vector<const OIIO::ImageBuf*>& images,
                        const std::vector<PhotometricLight>& lights, const PhotometricOptions& opt,
                        PhotometricResult& out, std::string& error) {
    const std::string who = "photometric_stereo: ";
    const size_t n = images.size();
    if (n < 3) return error = who + "needs at least 3 images, got " + std::to_string(n), false;
    if (n > size_t(kMaxLights))
        return error = who + "at most " + std::to_string(kMaxLights) + " images, got " + std::to_string(n),
               false;
    if (lights.size() != n)
        return error = who + std::to_string(n) + " images but " + std::to_string(lights.size()) + " lights",
               false;
    auto name = [&](size_t k) {
        std::string s = "image " + std::to_string(k);
        if (!lights[k].file.empty()) s += " ('" + lights[k].file.string() + "')";
        return s;
    };
    for (size_t k = 0; k < n; ++k)
        if (!images[k] || images[k]->spec().width <= 0 || images[k]->spec().height <= 0)
            return error = who + name(k) + " is empty", false;
    const int w = images[0]->spec().width, h = images[0]->spec().height, nc = images[0]->spec().nchannels;
    for (size_t k = 0; k < n; ++k) {
        const auto& s = images[k]->spec();
        if (s.width != w || s.height != h)
            return error = who + name(k) + " is " + std::to_string(s.width) + " x " +
                           std::to_string(s.height) + " but image 0 is " + std::to_string(w) + " x " +
                           std::to_string(h),
                   false;
        if (s.nchannels != nc)
            return error = who + name(k) + " has " + std::to_string(s.nchannels) +
                           " channels but image 0 has " + std::to_string(nc),
                   false;
        const std::string cs = s.get_string_attribute("oiio:ColorSpace");
        if (opt.require_linear && is_nonlinear_colorspace(cs))
            return error = who + name(k) + " is encoded '" + cs +
                           "' (not linear); convert it to linear first (OpenColorIO)",
                   false;
    }
    if (nc == 2) return error = who + "2-channel images are not supported (use grey or RGB)", false;
    std::vector<Vector3> dirs(n);
    std::vector<float> inv_intensity(n);
    for (size_t k = 0; k < n; ++k) {
        const auto& d = lights[k].direction;
        const double l = std::sqrt(double(d[0]) * d[0] + double(d[1]) * d[1] + double(d[2]) * d[2]);
        if (!(l > 1e-8) || !std::isfinite(l))
            return error = who + "light of " + name(k) + " has no direction", false;
        dirs[k] = {float(d[0] / l), float(d[1] / l), float(d[2] / l)};
        if (dirs[k][2] < 0.f)
            return error = who + "light of " + name(k) + " is below the surface (direction z < 0)", false;
        if (!(lights[k].intensity > 0.f) || !std::isfinite(lights[k].intensity))
            return error = who + "light of " + name(k) + " needs a positive intensity", false;
        inv_intensity[k] = 1.f / lights[k].intensity;
    }
    out.condition = light_condition_number(dirs);
    if (!(out.condition <= opt.max_condition))
        return error = who + "the lights are coplanar or ill-conditioned: condition number " +
                       fmt_number(out.condition) + " exceeds max_condition " + fmt_number(opt.max_condition),
               false;

    std::vector<PixelView> views;
    views.reserve(n);
    for (size_t k = 0; k < n; ++k) views.emplace_back(*images[k]);
    const size_t npx = size_t(w) * h;
    for (size_t k = 0; k < n; ++k)
        for (size_t i = 0; i < npx * nc; ++i)
            if (!std::isfinite(views[k].data[i]))
                return error = who + name(k) + " has NaN/Inf pixels (first at pixel " +
                               std::to_string(i / nc) + ")",
                       false;

    const SubsetTable table(dirs, opt.max_condition);
    const int ac = nc >= 3 ? 3 : 1;  // albedo channels
    std::vector<float> normal(npx * 3), albedo(npx * ac), residual(npx), valid(npx);
    std::vector<size_t> row_flagged(h, 0), row_dark(h, 0);
    const float shadow = std::max(0.f, opt.shadow_threshold);
    const int reject = std::max(0, opt.highlight_reject);

    tbb::parallel_for(tbb::blocked_range<int>(0, h, 8), [&](const tbb::blocked_range<int>& rows) {
        std::vector<float> scratch(3 * n), scratch2(3 * n);
        float g[kMaxLights], dot[kMaxLights];
        for (int y = rows.begin(); y < rows.end(); ++y) {
            for (int x = 0; x < w; ++x) {
                const size_t i = size_t(y) * w + x;
                float mx = 0.f;
                for (size_t k = 0; k < n; ++k) {
                    const float* s = views[k].data + i * nc;
                    const float v = matgraph::luminance(s, int(nc));
                    g[k] = v * inv_intensity[k];
                    mx = std::max(mx, g[k]);
                }
                auto flag = [&](bool dark) {
                    normal[i * 3] = normal[i * 3 + 1] = 0.f;
                    normal[i * 3 + 2] = 1.f;
                    for (int c = 0; c < ac; ++c) albedo[i * ac + c] = 0.f;
                    residual[i] = 0.f;
                    valid[i] = 0.f;
                    ++row_flagged[y];
                    if (dark) ++row_dark[y];
                };
                if (!(mx >= opt.dark_threshold) || mx <= 0.f) {
                    flag(true);
                    continue;
                }
                // A zero threshold turns shadow rejection off: every sample, black ones included, is used.
                const float thr = shadow * mx;
                uint32_t mask = 0;
                for (size_t k = 0; k < n; ++k)
                    if (shadow == 0.f || (g[k] >= thr && g[k] > 0.f)) mask |= 1u << k;
                const float* pinv = table.get(mask, scratch.data());
                if (!pinv) {
                    flag(false);
                    continue;
                }
                for (int r = 0; r < reject && std::popcount(mask) > 3; ++r) {
                    int brightest = -1;
                    for (size_t k = 0; k < n; ++k)
                        if ((mask >> k & 1u) && (brightest < 0 || g[k] > g[brightest])) brightest = int(k);
                    const uint32_t cand = mask & ~(1u << brightest);
                    float* buf = (pinv == scratch.data()) ? scratch2.data() : scratch.data();
                    const float* p2 = table.get(cand, buf);
                    if (!p2) break;
                    mask = cand;
                    pinv = p2;
                }
                double b[3] = {0.0, 0.0, 0.0};
                for (size_t k = 0; k < n; ++k) {
                    if (!(mask >> k & 1u)) continue;
                    for (int c = 0; c < 3; ++c) b[c] += double(pinv[c * n + k]) * g[k];
                }
                const double rho = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
                if (!(rho > 0.0) || !std::isfinite(rho)) {
                    flag(false);
                    continue;
                }
                const double nrm[3] = {b[0] / rho, b[1] / rho, b[2] / rho};
                double res2 = 0.0, den = 0.0;
                int used = 0;
                for (size_t k = 0; k < n; ++k) {
                    if (!(mask >> k & 1u)) continue;
                    dot[k] = float(nrm[0] * dirs[k][0] + nrm[1] * dirs[k][1] + nrm[2] * dirs[k][2]);
                    const double e = g[k] - rho * dot[k];
                    res2 += e * e;
                    den += double(dot[k]) * dot[k];
                    ++used;
                }
                for (int c = 0; c < 3; ++c) normal[i * 3 + c] = float(nrm[c]);
                if (ac == 1) {
                    albedo[i] = float(rho);
                } else {
                    for (int c = 0; c < 3; ++c) {
                        double num = 0.0;
                        for (size_t k = 0; k < n; ++k)
                            if (mask >> k & 1u)
                                num += double(views[k].data[i * nc + c]) * inv_intensity[k] * dot[k];
                        albedo[i * 3 + c] = den > 0.0 ? float(std::max(0.0, num / den)) : 0.f;
                    }
                }
                residual[i] = float(std::sqrt(res2 / std::max(used, 1)));
                valid[i] = 1.f;
            }
        }
    });
    out.flagged = out.dark = 0;
    for (int y = 0; y < h; ++y) out.flagged += row_flagged[y], out.dark += row_dark[y];
    if (out.flagged == npx)
        return error =
                   who + "no pixel has 3 usable lights" +
                   (out.dark == npx ? std::string(" (every pixel is dark in every image)") : std::string()),
               false;
    out.normal = image_from_pixels(w, h, 3, normal);
    out.normal.specmod().channelnames = {"X", "Y", "Z"};
    out.normal.specmod().attribute("oiio:ColorSpace", "Raw");
    out.albedo = image_from_pixels(w, h, ac, albedo);
    out.albedo.specmod().attribute("oiio:ColorSpace", "linear");
    out.residual = image_from_pixels(w, h, 1, residual);
    out.valid = image_from_pixels(w, h, 1, valid);
    return true;
}

}  // namespace matgraph::nodes
