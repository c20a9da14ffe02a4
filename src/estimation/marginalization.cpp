#include "estimation/marginalization.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <sstream>

#include "estimation/pose_parameterization.hpp"

namespace stagvio::estimation {

namespace {

bool contains(const std::vector<const double*>& v, const double* p) {
  return std::find(v.begin(), v.end(), p) != v.end();
}

}  // namespace

PriorFactor::PriorFactor(std::vector<ParameterBlockInfo> blocks, std::vector<double> x_lin, Eigen::MatrixXd J0,
                         Eigen::VectorXd r0)
    : blocks_(std::move(blocks)), x_lin_(std::move(x_lin)), J0_(std::move(J0)), r0_(std::move(r0)) {
  int off = 0, toff = 0;
  for (const ParameterBlockInfo& b : blocks_) {
    offsets_.push_back(off);
    tangent_offsets_.push_back(toff);
    sizes_.push_back(b.size);
    off += b.size;
    toff += b.tangentSize();
  }
  if (static_cast<int>(x_lin_.size()) != off || J0_.cols() != toff || J0_.rows() != r0_.size()) {
    throw InvalidArgumentError("PriorFactor: sizes of blocks, x_lin, J0 and r0 disagree");
  }
}

std::vector<double*> PriorFactor::blockPointers() const {
  std::vector<double*> out;
  for (const ParameterBlockInfo& b : blocks_) out.push_back(b.data);
  return out;
}

bool PriorFactor::involves(const double* data) const {
  for (const ParameterBlockInfo& b : blocks_)
    if (b.data == data) return true;
  return false;
}

bool PriorFactor::evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int n = static_cast<int>(J0_.cols());
  Eigen::VectorXd dx(n);
  for (std::size_t k = 0; k < blocks_.size(); ++k) {
    const ParameterBlockInfo& b = blocks_[k];
    const double* x0 = x_lin_.data() + offsets_[k];
    if (b.is_pose) {
      poseMinus(parameters[k], x0, dx.data() + tangent_offsets_[k]);
    } else {
      for (int i = 0; i < b.size; ++i) dx[tangent_offsets_[k] + i] = parameters[k][i] - x0[i];
    }
  }
  const int m = static_cast<int>(r0_.size());
  Eigen::Map<Eigen::VectorXd> res(residuals, m);
  res = r0_ + J0_ * dx;
  if (jacobians == nullptr) return true;
  for (std::size_t k = 0; k < blocks_.size(); ++k) {
    if (jacobians[k] == nullptr) continue;
    const ParameterBlockInfo& b = blocks_[k];
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[k], m, b.size);
    J.setZero();
    J.leftCols(b.tangentSize()) = J0_.middleCols(tangent_offsets_[k], b.tangentSize());
  }
  return true;
}

Marginalizer::Marginalizer(double eigen_threshold) : eigen_threshold_(eigen_threshold) {
  if (!(eigen_threshold > 0.0)) throw InvalidArgumentError("Marginalizer.eigen_threshold: must be > 0");
}

void Marginalizer::declareBlock(const ParameterBlockInfo& info) {
  if (index_.count(info.data) != 0) return;
  index_[info.data] = static_cast<int>(declared_.size());
  declared_.push_back(info);
}

void Marginalizer::setConstant(const double* data) {
  if (!contains(constant_, data)) constant_.push_back(data);
}

void Marginalizer::marginalize(const double* data) {
  if (!contains(marginalized_, data)) marginalized_.push_back(data);
}

void Marginalizer::addTerm(const Factor* factor, std::vector<double*> blocks, RobustLoss loss) {
  terms_.push_back({factor, std::move(blocks), loss});
}

namespace {

/// Pseudo-inverse of a symmetric block: eigenvalues at or below `threshold` count as 0.
Eigen::MatrixXd pseudoInverse(const Eigen::MatrixXd& A, double threshold) {
  if (A.rows() == 1) {
    Eigen::MatrixXd inv(1, 1);
    inv(0, 0) = A(0, 0) > threshold ? 1.0 / A(0, 0) : 0.0;
    return inv;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (A + A.transpose()));
  const Eigen::VectorXd ev = es.eigenvalues();
  Eigen::VectorXd inv(ev.size());
  for (int i = 0; i < ev.size(); ++i) inv[i] = ev[i] > threshold ? 1.0 / ev[i] : 0.0;
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

/// Schur complement of the trailing H.rows() - nk block onto the leading nk.
void schurOntoLeading(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, int nk, double threshold,
                      Eigen::MatrixXd* Hs, Eigen::VectorXd* gs) {
  const int nm = static_cast<int>(H.rows()) - nk;
  *Hs = H.topLeftCorner(nk, nk);
  *gs = g.head(nk);
  if (nm == 0) return;
  const Eigen::MatrixXd Hmm_inv = pseudoInverse(H.bottomRightCorner(nm, nm), threshold);
  const Eigen::MatrixXd Hkm = H.topRightCorner(nk, nm);
  *Hs -= Hkm * Hmm_inv * Hkm.transpose();
  *gs -= Hkm * Hmm_inv * g.tail(nm);
}

}  // namespace

std::unique_ptr<PriorFactor> Marginalizer::build(Status* status) const {
  *status = Status::Ok();
  // Per declared block: constant / marginalized flags and its column (-1: not
  // used by any term yet), so that the loops below do no searches.
  const std::size_t nd = declared_.size();
  std::vector<char> is_constant(nd, 0), is_marginalized(nd, 0);
  for (const double* p : constant_)
    if (const auto it = index_.find(p); it != index_.end()) is_constant[static_cast<std::size_t>(it->second)] = 1;
  for (const double* p : marginalized_)
    if (const auto it = index_.find(p); it != index_.end()) is_marginalized[static_cast<std::size_t>(it->second)] = 1;
  // Order: kept blocks (first appearance in the terms), then marginalized.
  std::vector<int> kept, marg;  // declared indices
  std::vector<char> seen(nd, 0);
  std::vector<std::vector<int>> term_blocks(terms_.size());  // declared index per block of each term
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Term& term = terms_[t];
    if (static_cast<int>(term.blocks.size()) != static_cast<int>(term.factor->parameterSizes().size())) {
      *status = Status::InvalidArgument("Marginalizer: a term's block count differs from its factor's");
      return nullptr;
    }
    for (double* p : term.blocks) {
      const auto it = index_.find(p);
      if (it == index_.end()) {
        *status = Status::InvalidArgument("Marginalizer: a term uses an undeclared parameter block");
        return nullptr;
      }
      const int d = it->second;
      term_blocks[t].push_back(d);
      const auto du = static_cast<std::size_t>(d);
      if (is_constant[du] || seen[du]) continue;
      seen[du] = 1;
      (is_marginalized[du] ? marg : kept).push_back(d);
    }
  }
  if (kept.empty()) {
    *status = Status::FailedPrecondition("Marginalizer: no block is left after marginalization");
    return nullptr;
  }
  std::vector<int> col(nd, -1);
  int n = 0;
  for (int d : kept) {
    col[static_cast<std::size_t>(d)] = n;
    n += declared_[static_cast<std::size_t>(d)].tangentSize();
  }
  const int nk = n;
  for (int d : marg) {
    col[static_cast<std::size_t>(d)] = n;
    n += declared_[static_cast<std::size_t>(d)].tangentSize();
  }
  H_ = Eigen::MatrixXd::Zero(n, n);
  g_ = Eigen::VectorXd::Zero(n);

  using RowMajorX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::vector<RowMajorX> J, Jw;  // reused across terms (same shapes mostly: no reallocation)
  std::vector<double*> jac_ptrs;
  std::vector<const double*> params;
  Eigen::VectorXd r;
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Term& term = terms_[t];
    const int m = term.factor->residualSize();
    const std::vector<int>& sizes = term.factor->parameterSizes();
    const std::size_t nb = sizes.size();
    if (J.size() < nb) {
      J.resize(nb);
      Jw.resize(nb);
    }
    jac_ptrs.resize(nb);
    r.resize(m);
    for (std::size_t k = 0; k < nb; ++k) {
      J[k].resize(m, sizes[k]);
      jac_ptrs[k] = J[k].data();
    }
    params.assign(term.blocks.begin(), term.blocks.end());
    if (!term.factor->evaluate(params.data(), r.data(), jac_ptrs.data()) || !r.allFinite()) {
      *status = Status::FailedPrecondition("Marginalizer: a residual could not be evaluated");
      return nullptr;
    }
    double rho = 0.0, drho = 1.0;
    term.loss.evaluate(r.squaredNorm(), &rho, &drho);
    const double w = std::sqrt(std::max(drho, 0.0));
    r *= w;
    const std::vector<int>& tb = term_blocks[t];
    for (std::size_t a = 0; a < nb; ++a) {
      const auto da = static_cast<std::size_t>(tb[a]);
      if (is_constant[da]) continue;
      Jw[a] = w * J[a].leftCols(declared_[da].tangentSize());
    }
    for (std::size_t a = 0; a < nb; ++a) {
      const auto da = static_cast<std::size_t>(tb[a]);
      if (is_constant[da]) continue;
      const int ta = declared_[da].tangentSize();
      const int ca = col[da];
      g_.segment(ca, ta).noalias() += Jw[a].transpose() * r;
      for (std::size_t c = 0; c < nb; ++c) {
        const auto dc = static_cast<std::size_t>(tb[c]);
        if (is_constant[dc]) continue;
        H_.block(ca, col[dc], ta, declared_[dc].tangentSize()).noalias() += Jw[a].transpose() * Jw[c];
      }
    }
  }

  // Schur complement onto the kept blocks. Marginalized blocks that share no
  // Hessian entry with another marginalized block (the inverse depths
  // anchored in a dropped frame: H_mm is diagonal there) are eliminated
  // first, each with its own small pseudo-inverse; the rest (the frame's
  // pose and speed/bias) then with the eigen-decomposed pseudo-inverse of
  // what is left. The same complement as one pseudo-inverse of the whole
  // H_mm whenever H_mm is well-conditioned, without its O(n_m^3)
  // eigen-decomposition.
  struct Span {
    int off, size;
  };
  std::vector<Span> isolated, rest;
  for (int d : marg) {
    const Span s{col[static_cast<std::size_t>(d)], declared_[static_cast<std::size_t>(d)].tangentSize()};
    const bool alone = H_.block(s.off, nk, s.size, s.off - nk).isZero(0.0) &&
                       H_.block(s.off, s.off + s.size, s.size, n - s.off - s.size).isZero(0.0);
    (alone ? isolated : rest).push_back(s);
  }
  Eigen::MatrixXd Hs;
  Eigen::VectorXd gs;
  if (isolated.empty()) {
    schurOntoLeading(H_, g_, nk, eigen_threshold_, &Hs, &gs);
  } else {
    std::vector<int> other;  // kept, then the non-isolated marginalized
    for (int i = 0; i < nk; ++i) other.push_back(i);
    for (const Span& s : rest)
      for (int i = 0; i < s.size; ++i) other.push_back(s.off + i);
    const int no = static_cast<int>(other.size());
    int ni = 0;
    for (const Span& s : isolated) ni += s.size;
    Eigen::MatrixXd H1(no, no), B(no, ni), BD(no, ni);
    Eigen::VectorXd g1(no), gi(ni);
    for (int a = 0; a < no; ++a) {
      g1[a] = g_[other[static_cast<std::size_t>(a)]];
      for (int c = 0; c < no; ++c) H1(a, c) = H_(other[static_cast<std::size_t>(a)], other[static_cast<std::size_t>(c)]);
    }
    int off = 0;
    for (const Span& s : isolated) {
      for (int a = 0; a < no; ++a) B.row(a).segment(off, s.size) = H_.row(other[static_cast<std::size_t>(a)]).segment(s.off, s.size);
      gi.segment(off, s.size) = g_.segment(s.off, s.size);
      BD.middleCols(off, s.size) =
          B.middleCols(off, s.size) * pseudoInverse(H_.block(s.off, s.off, s.size, s.size), eigen_threshold_);
      off += s.size;
    }
    H1.noalias() -= BD * B.transpose();
    g1.noalias() -= BD * gi;
    schurOntoLeading(H1, g1, nk, eigen_threshold_, &Hs, &gs);
  }
  Hs = 0.5 * (Hs + Hs.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hs);
  std::vector<int> keep;
  for (int i = 0; i < nk; ++i)
    if (es.eigenvalues()[i] > eigen_threshold_) keep.push_back(i);
  if (keep.empty()) {
    *status = Status::FailedPrecondition("Marginalizer: the prior carries no information");
    return nullptr;
  }
  const int rank = static_cast<int>(keep.size());
  Eigen::MatrixXd J0(rank, nk);
  Eigen::VectorXd r0(rank);
  for (int k = 0; k < rank; ++k) {
    const double s = std::sqrt(es.eigenvalues()[keep[static_cast<std::size_t>(k)]]);
    const Eigen::VectorXd v = es.eigenvectors().col(keep[static_cast<std::size_t>(k)]);
    J0.row(k) = s * v.transpose();
    r0[k] = v.dot(gs) / s;
  }
  std::vector<ParameterBlockInfo> blocks;
  std::vector<double> x_lin;
  for (int d : kept) {
    const ParameterBlockInfo& b = declared_[static_cast<std::size_t>(d)];
    blocks.push_back(b);
    x_lin.insert(x_lin.end(), b.data, b.data + b.size);
  }
  return std::make_unique<PriorFactor>(std::move(blocks), std::move(x_lin), std::move(J0), std::move(r0));
}

}  // namespace stagvio::estimation
