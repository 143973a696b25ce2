// gtest helpers for Status and StatusOr (as abseil's).
#pragma once

#include <gtest/gtest.h>

#include "vopt/engine/status.h"

#define VOPT_TEST_CONCAT_INNER(a, b) a##b
#define VOPT_TEST_CONCAT(a, b) VOPT_TEST_CONCAT_INNER(a, b)

namespace vopt::testing_detail {
// A copy of the status: `expr` may be a temporary whose status() is a reference into it.
inline engine::Status StatusOf(const engine::Status& s) { return s; }
template <class T>
engine::Status StatusOf(const engine::StatusOr<T>& s) {
  return s.status();
}
}  // namespace vopt::testing_detail

#define ASSERT_OK(expr)                                                            \
  do {                                                                             \
    const ::vopt::engine::Status vopt_s_ = ::vopt::testing_detail::StatusOf(expr); \
    ASSERT_TRUE(vopt_s_.ok()) << vopt_s_.message();                                \
  } while (0)

#define ASSERT_OK_AND_ASSIGN(lhs, expr) \
  ASSERT_OK_AND_ASSIGN_IMPL(VOPT_TEST_CONCAT(vopt_so_, __LINE__), lhs, expr)
#define ASSERT_OK_AND_ASSIGN_IMPL(tmp, lhs, expr)              \
  auto tmp = (expr);                                           \
  ASSERT_TRUE(tmp.ok()) << tmp.status().message();             \
  lhs = std::move(tmp).value()
