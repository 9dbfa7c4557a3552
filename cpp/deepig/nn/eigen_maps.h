// Eigen views of the nn kernels' flat row-major buffers (no copies): matrices, matrices
// with an outer stride, vectors; const and mutable.
#ifndef DEEPIG_NN_EIGEN_MAPS_H_
#define DEEPIG_NN_EIGEN_MAPS_H_

#include <Eigen/Core>

namespace deepig::nn {

template <typename T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename T>
using MapMat = Eigen::Map<RowMat<T>>;
template <typename T>
using CMapMat = Eigen::Map<const RowMat<T>>;
template <typename T>
using MapMatS = Eigen::Map<RowMat<T>, Eigen::Unaligned, Eigen::OuterStride<>>;
template <typename T>
using CMapMatS = Eigen::Map<const RowMat<T>, Eigen::Unaligned, Eigen::OuterStride<>>;
template <typename T>
using MapVec = Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, 1>>;
template <typename T>
using CMapVec = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, 1>>;

}  // namespace deepig::nn

#endif  // DEEPIG_NN_EIGEN_MAPS_H_
