// The yarn parameters the networks of Sec. 5.5 regress, one table for the dataset's labels,
// the training (which reads the table from dataset.json) and the inference (which reads it
// back from the models' manifest): the raw yarn's structure (Table 5.2's rows, with the ply
// count n as a class, Sec. 5.5.1) and the flyaway network's parameters (Table 5.A.2's columns).
// A label is the value mapped linearly from its Table 5.B.1 interval onto [0, 1].
#pragma once

#include <string>
#include <vector>

#include "yarn/yarn_params.h"

namespace knit {

enum class LabelGroup { Raw, Flyaway };

struct YarnLabel {
  const char* key;     ///< the yarn file's key (docs/yarn-format.md)
  const char* symbol;  ///< the seed's symbol
  LabelGroup group;
  bool integer;        ///< rounded when written back into a yarn
  double lo, hi;       ///< Table 5.B.1
  double (*get)(const YarnParams&);
  void (*set)(YarnParams&, double);
};

/// Every regressed parameter, raw yarn first, in the order of the networks' outputs.
const std::vector<YarnLabel>& yarnLabels();
/// The ply count is a class (Sec. 5.5.1: softmax over 2..6 plies), not a regressed label.
constexpr int kMinPlies = 2, kMaxPlies = 6;

/// The label of a yarn key, nullptr if the key is not regressed.
const YarnLabel* findLabel(const std::string& key);

double normalizeLabel(const YarnLabel& l, double value);
/// The inverse map, with the result clamped to the interval (a network may overshoot [0, 1]);
/// the interval is Table 5.B.1's, or as a network's description carries it.
double denormalizeLabel(double lo, double hi, double normalized);
inline double denormalizeLabel(const YarnLabel& l, double normalized) { return denormalizeLabel(l.lo, l.hi, normalized); }

const char* groupName(LabelGroup g);

}  // namespace knit
