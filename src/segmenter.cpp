#include "stagvio/segmenter.hpp"

namespace stagvio {

// Out of line so the vtables and typeinfo live in the library.
ImageEmbedding::~ImageEmbedding() = default;
ISegmenter::~ISegmenter() = default;

}  // namespace stagvio
