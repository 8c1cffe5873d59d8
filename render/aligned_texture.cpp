// matgraph — render/aligned_texture.cpp: 64-byte aligned, zero-padded textures and the pool that recycles
// their storage.
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>
#include <vector>

#include "render/shading.h"

namespace matgraph::render {

namespace {

// Storage of destroyed AlignedTextures, kept for the next one of the same size. An interactive session
// rebuilds the same derived textures every frame, and a fresh page costs a fault on first touch: measured,
// allocating and touching a new 4 MiB texture cost more than packing it.
class StoragePool {
public:
    float* take(size_t bytes) {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            for (size_t i = 0; i < free_.size(); ++i)
                if (free_[i].first == bytes) {
                    float* p = free_[i].second;
                    held_ -= bytes;
                    free_.erase(free_.begin() + std::ptrdiff_t(i));
                    return p;
                }
        }
        return static_cast<float*>(std::aligned_alloc(64, bytes));
    }
    void give(float* p, size_t bytes) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (held_ + bytes > kMaxHeldBytes || free_.size() >= kMaxHeld) {
            std::free(p);
            return;
        }
        free_.emplace_back(bytes, p);
        held_ += bytes;
    }

private:
    static constexpr size_t kMaxHeldBytes = size_t(256) << 20, kMaxHeld = 8;
    std::mutex mutex_;
    std::vector<std::pair<size_t, float*>> free_;
    size_t held_ = 0;
};

StoragePool& storage_pool() {
    static StoragePool* pool = new StoragePool();  // never destroyed: textures may outlive static destruction
    return *pool;
}

}  // namespace

AlignedTexture::AlignedTexture(int width, int height, int channels)
    : width_(std::max(width, 1)), height_(std::max(height, 1)), channels_(std::max(channels, 1)) {
    const size_t texel_floats = size_t(width_) * size_t(height_) * size_t(channels_);
    const size_t bytes = ((texel_floats + 16) * sizeof(float) + 63) / 64 * 64;  // aligned_alloc: a multiple of 64
    data_ = std::unique_ptr<float[], Free>(storage_pool().take(bytes), Free{bytes});
    if (!data_) throw std::bad_alloc();
    std::fill(data_.get() + texel_floats, data_.get() + bytes / sizeof(float), 0.0f);
}

void AlignedTexture::Free::operator()(float* p) const { storage_pool().give(p, bytes); }
}  // namespace matgraph::render
