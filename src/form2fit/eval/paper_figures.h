#pragma once
/// The paper's own results (Tables I-III of ../shared/paper/form2fit.tex, real robot), printed
/// beside ours. One place for these numbers.

#include <optional>
#include <string>

namespace form2fit::eval {

/// Mean assembly success the paper reports for a kit spec as `eval success` takes it
/// ("tape-runner", "tape-runner,tape-runner,black-floss,black-floss", ...): Table II for single
/// training kits (per-object rates averaged), Table III for the novel configurations, 0.86 ("over
/// 86%") for novel kits. nullopt when the paper has no figure.
inline std::optional<double> PaperSuccess(const std::string& kits, bool novel) {
  if (kits == "tape-runner") return 0.90;
  if (kits == "black-floss") return 0.95;
  if (kits == "fruits") return (0.65 + 0.60 + 0.95 + 0.90) / 4;
  if (kits == "zoo-animals") return (0.90 + 0.95 + 0.95 + 0.95 + 0.85) / 5;
  if (kits == "deodorants") return (1.00 + 1.00 + 1.00 + 0.90 + 0.85) / 5;
  if (kits == "tape-runner,tape-runner,tape-runner") return (1.00 + 0.95 + 0.85) / 3;
  if (kits == "tape-runner,tape-runner,black-floss,black-floss") return (0.80 + 1.00 + 1.00 + 0.95) / 4;
  if (novel) return 0.86;
  return std::nullopt;
}

/// Table I, ADD-AUC (unnormalised, perfect = 0.1): Form2Fit and ORB-PE per training kit.
struct AucFigures {
  double form2fit, orb_pe;
};
inline std::optional<AucFigures> PaperAddAuc(const std::string& kit) {
  if (kit == "tape-runner") return AucFigures{0.097, 0.081};
  if (kit == "black-floss") return AucFigures{0.096, 0.095};
  if (kit == "zoo-animals") return AucFigures{0.094, 0.097};
  if (kit == "fruits") return AucFigures{0.089, 0.084};
  return std::nullopt;
}

}  // namespace form2fit::eval
