#include "common/learner/sum_tree.h"

#include "absl/base/internal/raw_logging.h"

namespace scoe {

SumTree::SumTree(int capacity) : capacity_(capacity) {
  ABSL_RAW_CHECK(capacity >= 1, "SumTree: capacity must be positive");
  base_ = 1;
  while (base_ < capacity) base_ *= 2;
  nodes_.assign(2 * static_cast<size_t>(base_), 0.0);
}

void SumTree::Set(int leaf, double value) {
  ABSL_RAW_CHECK(leaf >= 0 && leaf < capacity_, "SumTree: leaf out of range");
  ABSL_RAW_CHECK(value >= 0, "SumTree: negative value");
  int i = base_ + leaf;
  nodes_[i] = value;
  for (i /= 2; i >= 1; i /= 2) nodes_[i] = nodes_[2 * i] + nodes_[2 * i + 1];
}

int SumTree::Find(double mass) const {
  ABSL_RAW_CHECK(Total() > 0, "SumTree: Find on an empty tree");
  int i = 1;
  while (i < base_) {
    const double left = nodes_[2 * i];
    // A right subtree of zero mass is never entered, so rounding at the top
    // end lands on the last positive leaf.
    if (mass < left || nodes_[2 * i + 1] <= 0) {
      i = 2 * i;
    } else {
      mass -= left;
      i = 2 * i + 1;
    }
  }
  return i - base_;
}

}  // namespace scoe
