#pragma once
/// \file estimation/marginal_covariance.hpp
/// Marginal covariance of chosen parameter blocks of a linearized
/// least-squares problem: the blocks of (J^T J)^-1, with J the Jacobian of
/// every term at the current estimates (robust losses applied as the
/// square-root weight sqrt(rho'(|r|^2)), as marginalization.hpp does), pose
/// blocks in their 6-dim tangent (pose_parameterization.hpp).
///
/// Cost: blocks declared `local` (the window's inverse depths) are
/// eliminated one at a time by their Schur complement onto the blocks they
/// share a term with, so they must not share a term with another local
/// block; the remaining "dense" system (the frames, the calibration) is
/// factored once by Cholesky and solved for the requested columns only.

#include <Eigen/Core>
#include <unordered_map>
#include <vector>

#include "estimation/factor.hpp"
#include "estimation/marginalization.hpp"
#include "stagvio/core/status.hpp"

namespace stagvio::estimation {

class MarginalCovariance {
 public:
  /// Declares a block; `local`: eliminated first (see the file comment).
  /// Re-declaring is a no-op.
  void declareBlock(const ParameterBlockInfo& info, bool local = false);
  /// A constant block (its Jacobian columns are dropped).
  void setConstant(const double* data);
  /// A residual block evaluated at the blocks' current values (`factor`
  /// must outlive compute(); its blocks declared before).
  void addTerm(const Factor* factor, std::vector<double*> blocks, RobustLoss loss = {});

  /// The joint covariance of the blocks `of` (non-local, non-constant; in
  /// that order, tangent-sized). FailedPrecondition when a term cannot be
  /// evaluated, a block is undeclared or misused, or the information of the
  /// dense system is not positive definite (a gauge left free).
  Status compute(const std::vector<const double*>& of, Eigen::MatrixXd* covariance) const;

 private:
  struct Block {
    ParameterBlockInfo info;
    bool local = false;
    bool constant = false;
  };
  struct Term {
    const Factor* factor;
    std::vector<double*> blocks;
    std::size_t ids_begin;  ///< its blocks' indices in term_ids_
    RobustLoss loss;
  };
  std::vector<Block> blocks_;
  std::vector<int> term_ids_;  ///< into blocks_, -1 for an undeclared block
  std::unordered_map<const double*, int> index_;
  std::vector<Term> terms_;
};

}  // namespace stagvio::estimation
