// A sum tree over a fixed number of non-negative leaf values: set a leaf and
// find the leaf where a prefix sum falls in O(log n). The sampling structure
// of proportional prioritized replay. Every inner node is recomputed as the
// sum of its two children, so the tree is a pure function of its leaves
// (rebuilding it from saved leaves gives the same bits). Not thread-safe.
#ifndef SCOE_COMMON_LEARNER_SUM_TREE_H_
#define SCOE_COMMON_LEARNER_SUM_TREE_H_

#include <vector>

namespace scoe {

class SumTree {
 public:
  explicit SumTree(int capacity);

  int capacity() const { return capacity_; }
  // value >= 0 (checked).
  void Set(int leaf, double value);
  double Get(int leaf) const { return nodes_[base_ + leaf]; }
  double Total() const { return nodes_[1]; }
  // The leaf i with sum(leaves < i) <= mass < sum(leaves <= i), for mass in
  // [0, Total()); a mass at or beyond Total() (rounding) gives the last leaf
  // with a positive value. Requires Total() > 0.
  int Find(double mass) const;

 private:
  int capacity_;
  int base_;                   // first leaf's node index (a power of two)
  std::vector<double> nodes_;  // 1-based heap layout, nodes_[1] = total
};

}  // namespace scoe

#endif  // SCOE_COMMON_LEARNER_SUM_TREE_H_
