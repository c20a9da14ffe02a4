#include "estimation/marginal_covariance.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace stagvio::estimation {

namespace {

using RowMajorX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
constexpr std::size_t kMaxSmallBlocks = 6;

/// Pseudo-inverse of a small symmetric positive semi-definite matrix
/// (Cholesky when it is well conditioned, the common case).
Eigen::MatrixXd smallPseudoInverse(const Eigen::MatrixXd& H) {
  if (H.rows() == 1) return Eigen::MatrixXd::Constant(1, 1, H(0, 0) > 1e-300 ? 1.0 / H(0, 0) : 0.0);
  Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() == Eigen::Success) {
    const Eigen::VectorXd d = llt.matrixLLT().diagonal();
    if (d.minCoeff() > 1e-6 * d.maxCoeff()) return llt.solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (H + H.transpose()));
  const double max_ev = es.eigenvalues().cwiseAbs().maxCoeff();
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(H.rows());
  for (int i = 0; i < H.rows(); ++i) {
    const double ev = es.eigenvalues()[i];
    if (ev > 1e-12 * std::max(max_ev, 1e-300)) inv[i] = 1.0 / ev;
  }
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

void MarginalCovariance::declareBlock(const ParameterBlockInfo& info, bool local) {
  if (index_.count(info.data) != 0) return;
  index_[info.data] = static_cast<int>(blocks_.size());
  blocks_.push_back({info, local, false});
}

void MarginalCovariance::setConstant(const double* data) {
  auto it = index_.find(data);
  if (it != index_.end()) blocks_[static_cast<std::size_t>(it->second)].constant = true;
}

void MarginalCovariance::addTerm(const Factor* factor, std::vector<double*> blocks, RobustLoss loss) {
  const std::size_t begin = term_ids_.size();
  for (double* p : blocks) {
    auto it = index_.find(p);
    term_ids_.push_back(it == index_.end() ? -1 : it->second);
  }
  terms_.push_back({factor, std::move(blocks), begin, loss});
}

Status MarginalCovariance::compute(const std::vector<const double*>& of, Eigen::MatrixXd* covariance) const {
  const std::size_t nb = blocks_.size();
  std::vector<int> want;
  int n_out = 0;
  for (const double* p : of) {
    auto it = index_.find(p);
    const Block* b = it == index_.end() ? nullptr : &blocks_[static_cast<std::size_t>(it->second)];
    if (b == nullptr || b->local || b->constant ||
        std::find(want.begin(), want.end(), it->second) != want.end()) {
      return Status::FailedPrecondition(
          "MarginalCovariance: a requested block is undeclared, local, constant or repeated");
    }
    want.push_back(it->second);
    n_out += b->info.tangentSize();
  }
  // Dense columns: every non-local, non-constant block, the requested ones
  // last (their marginal is then the trailing block of the Cholesky factor).
  std::vector<int> col(nb, -1);
  int n = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    if (blocks_[b].local || blocks_[b].constant) continue;
    if (std::find(want.begin(), want.end(), static_cast<int>(b)) != want.end()) continue;
    col[b] = n;
    n += blocks_[b].info.tangentSize();
  }
  for (int id : want) {
    col[static_cast<std::size_t>(id)] = n;
    n += blocks_[static_cast<std::size_t>(id)].info.tangentSize();
  }
  if (n_out == 0) return Status::FailedPrecondition("MarginalCovariance: nothing to compute");

  // Each local block's own information H_ll and its coupling C = H_l,dense
  // over the dense blocks it shares a term with, in a compact column layout
  // (pass 1: the layout; pass 2: the sums).
  struct LocalInfo {
    Eigen::MatrixXd H_ll;
    Eigen::MatrixXd C;
    std::vector<std::pair<int, int>> dense;  ///< (dense block, its first column in C)
    int width = 0;
  };
  std::vector<int> local_of(nb, -1);
  std::vector<LocalInfo> locals;
  std::vector<int> term_local(terms_.size(), -1);
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Term& term = terms_[t];
    if (term.blocks.size() != term.factor->parameterSizes().size()) {
      return Status::FailedPrecondition("MarginalCovariance: a term's block count");
    }
    int local_id = -1;
    const int* term_ids = term_ids_.data() + term.ids_begin;
    for (std::size_t k = 0; k < term.blocks.size(); ++k) {
      const int id = term_ids[k];
      if (id < 0) return Status::FailedPrecondition("MarginalCovariance: a term uses an undeclared block");
      const Block& b = blocks_[static_cast<std::size_t>(id)];
      if (!b.local || b.constant) continue;
      if (local_id >= 0 && local_id != id) {
        return Status::FailedPrecondition("MarginalCovariance: a term couples two local blocks");
      }
      local_id = id;
    }
    if (local_id < 0) continue;
    if (local_of[static_cast<std::size_t>(local_id)] < 0) {
      local_of[static_cast<std::size_t>(local_id)] = static_cast<int>(locals.size());
      locals.emplace_back();
    }
    const int li = local_of[static_cast<std::size_t>(local_id)];
    term_local[t] = li;
    LocalInfo& L = locals[static_cast<std::size_t>(li)];
    for (std::size_t k = 0; k < term.blocks.size(); ++k) {
      const int id = term_ids[k];
      if (col[static_cast<std::size_t>(id)] < 0) continue;
      bool known = false;
      for (const auto& d : L.dense) known = known || d.first == id;
      if (known) continue;
      L.dense.emplace_back(id, L.width);
      L.width += blocks_[static_cast<std::size_t>(id)].info.tangentSize();
    }
  }
  for (std::size_t b = 0; b < nb; ++b) {
    const int li = local_of[b];
    if (li < 0) continue;
    const int t = blocks_[b].info.tangentSize();
    locals[static_cast<std::size_t>(li)].H_ll = Eigen::MatrixXd::Zero(t, t);
    locals[static_cast<std::size_t>(li)].C = Eigen::MatrixXd::Zero(t, locals[static_cast<std::size_t>(li)].width);
  }
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);

  std::vector<RowMajorX> J;
  std::vector<double*> jac_ptrs;
  std::vector<const double*> params;
  std::vector<int> dcol, toff;
  Eigen::MatrixXd Jt, G;
  Eigen::VectorXd r;
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Term& term = terms_[t];
    const int m = term.factor->residualSize();
    const std::vector<int>& sizes = term.factor->parameterSizes();
    const std::size_t k_blocks = sizes.size();
    const int* ids = term_ids_.data() + term.ids_begin;
    if (J.size() < k_blocks) J.resize(k_blocks);
    jac_ptrs.resize(k_blocks);
    r.resize(m);
    for (std::size_t k = 0; k < k_blocks; ++k) {
      if (blocks_[static_cast<std::size_t>(ids[k])].constant) {
        jac_ptrs[k] = nullptr;  // not needed
        continue;
      }
      J[k].resize(m, sizes[k]);
      jac_ptrs[k] = J[k].data();
    }
    params.assign(term.blocks.begin(), term.blocks.end());
    if (!term.factor->evaluate(params.data(), r.data(), jac_ptrs.data()) || !r.allFinite()) {
      return Status::FailedPrecondition("MarginalCovariance: a residual could not be evaluated");
    }
    double rho = 0.0, drho = 1.0;
    term.loss.evaluate(r.squaredNorm(), &rho, &drho);
    const double w = std::sqrt(std::max(drho, 0.0));
    LocalInfo* L = term_local[t] >= 0 ? &locals[static_cast<std::size_t>(term_local[t])] : nullptr;
    // Where each block's columns go: S (dense) or the local's C.
    dcol.assign(k_blocks, -1);
    if (L != nullptr) {
      for (std::size_t k = 0; k < k_blocks; ++k)
        for (const auto& d : L->dense)
          if (d.first == ids[k]) dcol[k] = d.second;
    }
    // The term's Hessian, block by block, summed into S (its block lower
    // triangle; mirrored below), H_ll or C. Small terms (the reprojections:
    // 2 rows, blocks of at most 6 columns) in fixed-size arithmetic, the
    // common case by far; others through the product G of their weighted
    // Jacobian over the free blocks.
    bool small = m <= 2 && k_blocks <= kMaxSmallBlocks;
    for (std::size_t k = 0; k < k_blocks && small; ++k)
      small = blocks_[static_cast<std::size_t>(ids[k])].info.tangentSize() <= 6;
    if (small) {
      std::array<Eigen::Matrix<double, 2, 6>, kMaxSmallBlocks> Js;
      for (std::size_t k = 0; k < k_blocks; ++k) {
        if (jac_ptrs[k] == nullptr) continue;
        const int tk = blocks_[static_cast<std::size_t>(ids[k])].info.tangentSize();
        Js[k].setZero();
        Js[k].topLeftCorner(m, tk) = w * J[k].leftCols(tk);
      }
      for (std::size_t a = 0; a < k_blocks; ++a) {
        if (jac_ptrs[a] == nullptr) continue;
        const Block& ba = blocks_[static_cast<std::size_t>(ids[a])];
        const int ta = ba.info.tangentSize();
        for (std::size_t c = 0; c < k_blocks; ++c) {
          if (jac_ptrs[c] == nullptr) continue;
          const Block& bc = blocks_[static_cast<std::size_t>(ids[c])];
          const int tc = bc.info.tangentSize();
          if (!ba.local && !bc.local) {
            const int ra = col[static_cast<std::size_t>(ids[a])], rc = col[static_cast<std::size_t>(ids[c])];
            if (rc > ra) continue;
            const Eigen::Matrix<double, 6, 6> P = Js[a].transpose() * Js[c];
            if (ta == 6 && tc == 6) {
              S.block<6, 6>(ra, rc) += P;
            } else {
              S.block(ra, rc, ta, tc) += P.topLeftCorner(ta, tc);
            }
          } else if (ba.local && bc.local) {
            L->H_ll += (Js[a].transpose() * Js[c]).topLeftCorner(ta, tc);
          } else if (ba.local) {
            L->C.middleCols(dcol[c], tc) += (Js[a].transpose() * Js[c]).topLeftCorner(ta, tc);
          }
        }
      }
      continue;
    }
    toff.assign(k_blocks, -1);
    int tw = 0;
    for (std::size_t k = 0; k < k_blocks; ++k) {
      if (jac_ptrs[k] == nullptr) continue;
      toff[k] = tw;
      tw += blocks_[static_cast<std::size_t>(ids[k])].info.tangentSize();
    }
    Jt.resize(m, tw);
    for (std::size_t k = 0; k < k_blocks; ++k) {
      if (toff[k] < 0) continue;
      const int tk = blocks_[static_cast<std::size_t>(ids[k])].info.tangentSize();
      Jt.middleCols(toff[k], tk) = w * J[k].leftCols(tk);
    }
    G.noalias() = Jt.transpose() * Jt;
    for (std::size_t a = 0; a < k_blocks; ++a) {
      if (toff[a] < 0) continue;
      const Block& ba = blocks_[static_cast<std::size_t>(ids[a])];
      const int ta = ba.info.tangentSize();
      for (std::size_t c = 0; c < k_blocks; ++c) {
        if (toff[c] < 0) continue;
        const Block& bc = blocks_[static_cast<std::size_t>(ids[c])];
        const int tc = bc.info.tangentSize();
        const auto g = G.block(toff[a], toff[c], ta, tc);
        if (!ba.local && !bc.local) {
          const int ra = col[static_cast<std::size_t>(ids[a])], rc = col[static_cast<std::size_t>(ids[c])];
          if (rc <= ra) S.block(ra, rc, ta, tc) += g;
        } else if (ba.local && bc.local) {
          L->H_ll += g;
        } else if (ba.local) {
          L->C.middleCols(dcol[c], tc) += g;
        }
      }
    }
  }

  // Schur complement of each local block, S -= C^T H_ll^+ C, on the block
  // lower triangle of the pairs of dense blocks it touches. A scalar block
  // (an inverse depth) is a rank-one update, pose pairs in fixed-size
  // arithmetic; larger ones go through M = C^T H_ll^+ C.
  Eigen::MatrixXd M;
  for (const LocalInfo& L : locals) {
    if (L.width == 0) continue;
    const bool scalar = L.H_ll.rows() == 1;
    const double h_inv = scalar && L.H_ll(0, 0) > 1e-300 ? 1.0 / L.H_ll(0, 0) : 0.0;
    if (!scalar) M.noalias() = L.C.transpose() * (smallPseudoInverse(L.H_ll) * L.C);
    for (const auto& [da, ca] : L.dense) {
      const int ta = blocks_[static_cast<std::size_t>(da)].info.tangentSize();
      const int ra = col[static_cast<std::size_t>(da)];
      for (const auto& [dc, cc] : L.dense) {
        const int rc = col[static_cast<std::size_t>(dc)];
        if (rc > ra) continue;
        const int tc = blocks_[static_cast<std::size_t>(dc)].info.tangentSize();
        if (!scalar) {
          S.block(ra, rc, ta, tc) -= M.block(ca, cc, ta, tc);
        } else if (ta == 6 && tc == 6) {
          const Eigen::Matrix<double, 6, 1> ua = h_inv * L.C.block<1, 6>(0, ca).transpose();
          const Eigen::Matrix<double, 1, 6> uc = L.C.block<1, 6>(0, cc);
          S.block<6, 6>(ra, rc).noalias() -= ua * uc;
        } else {
          S.block(ra, rc, ta, tc).noalias() -= h_inv * L.C.middleCols(ca, ta).transpose() * L.C.middleCols(cc, tc);
        }
      }
    }
  }
  S.triangularView<Eigen::StrictlyUpper>() = S.transpose();
  if (!S.allFinite()) return Status::FailedPrecondition("MarginalCovariance: the information is not finite");
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) {
    return Status::FailedPrecondition("MarginalCovariance: the information is not positive definite (a free gauge?)");
  }
  // Marginal of the trailing (requested) blocks: (L_ww L_ww^T)^-1.
  const Eigen::MatrixXd Lw_inv = llt.matrixLLT().bottomRightCorner(n_out, n_out).triangularView<Eigen::Lower>().solve(
      Eigen::MatrixXd::Identity(n_out, n_out));
  covariance->noalias() = Lw_inv.transpose() * Lw_inv;
  if (!covariance->allFinite()) return Status::FailedPrecondition("MarginalCovariance: the covariance is not finite");
  return Status::Ok();
}

}  // namespace stagvio::estimation
