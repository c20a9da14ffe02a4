#include "estimation/factor.hpp"

#include <utility>

#include "stagvio/core/status.hpp"

namespace stagvio::estimation {

Factor::~Factor() = default;

FirstEstimateFactor::FirstEstimateFactor(const Factor* inner, std::vector<const double*> first)
    : inner_(inner), first_(std::move(first)) {
  if (inner_ == nullptr || first_.size() != inner_->parameterSizes().size()) {
    throw InvalidArgumentError("FirstEstimateFactor: one first estimate (or null) per parameter block of inner");
  }
  for (const double* f : first_) active_ = active_ || f != nullptr;
}

bool FirstEstimateFactor::evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  if (jacobians == nullptr || !active_) return inner_->evaluate(parameters, residuals, jacobians);
  std::vector<const double*> at(first_.size());
  for (std::size_t k = 0; k < at.size(); ++k) at[k] = first_[k] != nullptr ? first_[k] : parameters[k];
  std::vector<double> scratch(static_cast<std::size_t>(inner_->residualSize()));
  if (!inner_->evaluate(at.data(), scratch.data(), jacobians)) return inner_->evaluate(parameters, residuals, jacobians);
  return inner_->evaluate(parameters, residuals, nullptr);
}

}  // namespace stagvio::estimation
