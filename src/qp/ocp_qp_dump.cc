#include "swarmpc/qp/ocp_qp_dump.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// -----------------------------------------------------------------------------------

void AppendNumber(double v, std::string* line) {
  char buffer[32];
  // %.17g round-trips every double; glibc spells the infinities "inf" and "-inf".
  const int n = std::snprintf(buffer, sizeof buffer, "%.17g", v);
  line->push_back(' ');
  line->append(buffer, static_cast<size_t>(n));
}

void WriteVector(const char* name, const Eigen::VectorXd& v, std::ostream& out) {
  std::string line = std::string(name) + " " + std::to_string(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) AppendNumber(v[i], &line);
  line.push_back('\n');
  out << line;
}

void WriteMatrix(const char* name, const Eigen::MatrixXd& m, std::ostream& out) {
  out << name << ' ' << m.rows() << ' ' << m.cols() << '\n';
  if (m.cols() == 0) return;
  std::string line;
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    line.clear();
    for (Eigen::Index j = 0; j < m.cols(); ++j) AppendNumber(m(i, j), &line);
    line.push_back('\n');
    out << line;
  }
}

/// Whitespace-separated tokens of a dump with their line numbers; '#' starts a comment.
class DumpTokens {
 public:
  explicit DumpTokens(std::istream& in) {
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      std::istringstream words(line);
      std::string word;
      while (words >> word) tokens_.emplace_back(std::move(word), number);
    }
    last_line_ = number;
  }

  bool done() const { return next_ >= tokens_.size(); }
  size_t remaining() const { return tokens_.size() - next_; }
  int line() const { return done() ? last_line_ : tokens_[next_].second; }

  bool Fail(const std::string& message, std::string* error) const {
    if (error != nullptr) *error = "line " + std::to_string(line()) + ": " + message;
    return false;
  }
  bool Expect(const std::string& word, std::string* error) {
    if (done()) return Fail("expected '" + word + "', got end of file", error);
    if (tokens_[next_].first != word) {
      return Fail("expected '" + word + "', got '" + tokens_[next_].first + "'", error);
    }
    ++next_;
    return true;
  }
  bool Int(const char* what, long max, long* value, std::string* error) {
    if (done()) return Fail(std::string("expected ") + what + ", got end of file", error);
    const std::string& t = tokens_[next_].first;
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(t.c_str(), &end, 10);
    if (end == t.c_str() || *end != '\0' || errno != 0 || v < 0 || v > max) {
      return Fail(std::string("expected ") + what + " (an integer 0.." + std::to_string(max) +
                      "), got '" + t + "'",
                  error);
    }
    ++next_;
    *value = v;
    return true;
  }
  bool Number(double* value, std::string* error) {
    if (done()) return Fail("expected a number, got end of file", error);
    const std::string& t = tokens_[next_].first;
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0') return Fail("expected a number, got '" + t + "'", error);
    ++next_;
    *value = v;
    return true;
  }

 private:
  std::vector<std::pair<std::string, int>> tokens_;
  size_t next_ = 0;
  int last_line_ = 0;
};

constexpr long kMaxDumpDimension = 100000;

bool ReadVector(DumpTokens& in, const char* name, Eigen::VectorXd* v, std::string* error) {
  long n = 0;
  if (!in.Expect(name, error) || !in.Int("a size", kMaxDumpDimension, &n, error)) return false;
  if (static_cast<size_t>(n) > in.remaining()) {
    return in.Fail(std::string(name) + ": " + std::to_string(n) + " values announced", error);
  }
  v->resize(n);
  for (long i = 0; i < n; ++i) {
    if (!in.Number(&(*v)[i], error)) return false;
  }
  return true;
}

bool ReadMatrix(DumpTokens& in, const char* name, Eigen::MatrixXd* m, std::string* error) {
  long rows = 0, cols = 0;
  if (!in.Expect(name, error) || !in.Int("a row count", kMaxDumpDimension, &rows, error) ||
      !in.Int("a column count", kMaxDumpDimension, &cols, error)) {
    return false;
  }
  if (static_cast<size_t>(rows) * static_cast<size_t>(cols) > in.remaining()) {
    return in.Fail(std::string(name) + ": " + std::to_string(rows) + " x " + std::to_string(cols) +
                       " values announced",
                   error);
  }
  m->resize(rows, cols);
  for (long i = 0; i < rows; ++i) {
    for (long j = 0; j < cols; ++j) {
      if (!in.Number(&(*m)(i, j), error)) return false;
    }
  }
  return true;
}

}  // namespace

// --- dump -----------------------------------------------------------------------------------

void WriteOcpQpDump(const OcpQp& qp, std::ostream& out, const std::string& comment) {
  if (!comment.empty()) {
    std::istringstream lines(comment);
    std::string line;
    while (std::getline(lines, line)) out << "# " << line << '\n';
  }
  out << "swarmpc-ocp-qp 1\n";
  out << "horizon " << qp.horizon() << '\n';
  WriteVector("x0", qp.x0, out);
  for (int k = 0; k <= qp.horizon(); ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    out << "stage " << k << ' ' << st.nx() << ' ' << st.nu() << ' ' << st.ng() << '\n';
    WriteMatrix("A", st.A, out);
    WriteMatrix("B", st.B, out);
    WriteVector("c", st.c, out);
    WriteMatrix("Q", st.Q, out);
    WriteMatrix("S", st.S, out);
    WriteMatrix("R", st.R, out);
    WriteVector("q", st.q, out);
    WriteVector("r", st.r, out);
    WriteVector("x_lo", st.x_lo, out);
    WriteVector("x_hi", st.x_hi, out);
    WriteVector("u_lo", st.u_lo, out);
    WriteVector("u_hi", st.u_hi, out);
    WriteMatrix("C", st.C, out);
    WriteMatrix("D", st.D, out);
    WriteVector("d_lo", st.d_lo, out);
    WriteVector("d_hi", st.d_hi, out);
    WriteVector("x_soft_l2", st.x_soft_l2, out);
    WriteVector("x_soft_l1", st.x_soft_l1, out);
    WriteVector("d_soft_l2", st.d_soft_l2, out);
    WriteVector("d_soft_l1", st.d_soft_l1, out);
  }
  out << "end\n";
}

bool ReadOcpQpDump(std::istream& in, OcpQp* qp, std::string* error) {
  DumpTokens t(in);
  long version = 0, horizon = 0;
  if (!t.Expect("swarmpc-ocp-qp", error) || !t.Int("a format version", 1000, &version, error)) {
    return false;
  }
  if (version != 1) return t.Fail("unsupported format version " + std::to_string(version), error);
  if (!t.Expect("horizon", error) || !t.Int("a horizon", kMaxDumpDimension, &horizon, error)) {
    return false;
  }
  OcpQp result;
  if (!ReadVector(t, "x0", &result.x0, error)) return false;
  result.stages.resize(static_cast<size_t>(horizon) + 1);
  for (long k = 0; k <= horizon; ++k) {
    OcpQpStage& st = result.stages[static_cast<size_t>(k)];
    long index = 0, nx = 0, nu = 0, ng = 0;
    if (!t.Expect("stage", error) || !t.Int("a stage index", horizon, &index, error)) return false;
    if (index != k) {
      return t.Fail("expected stage " + std::to_string(k) + ", got " + std::to_string(index),
                    error);
    }
    if (!t.Int("nx", kMaxDumpDimension, &nx, error) ||
        !t.Int("nu", kMaxDumpDimension, &nu, error) ||
        !t.Int("ng", kMaxDumpDimension, &ng, error)) {
      return false;
    }
    const int line = t.line();
    if (!ReadMatrix(t, "A", &st.A, error) || !ReadMatrix(t, "B", &st.B, error) ||
        !ReadVector(t, "c", &st.c, error) || !ReadMatrix(t, "Q", &st.Q, error) ||
        !ReadMatrix(t, "S", &st.S, error) || !ReadMatrix(t, "R", &st.R, error) ||
        !ReadVector(t, "q", &st.q, error) || !ReadVector(t, "r", &st.r, error) ||
        !ReadVector(t, "x_lo", &st.x_lo, error) || !ReadVector(t, "x_hi", &st.x_hi, error) ||
        !ReadVector(t, "u_lo", &st.u_lo, error) || !ReadVector(t, "u_hi", &st.u_hi, error) ||
        !ReadMatrix(t, "C", &st.C, error) || !ReadMatrix(t, "D", &st.D, error) ||
        !ReadVector(t, "d_lo", &st.d_lo, error) || !ReadVector(t, "d_hi", &st.d_hi, error) ||
        !ReadVector(t, "x_soft_l2", &st.x_soft_l2, error) ||
        !ReadVector(t, "x_soft_l1", &st.x_soft_l1, error) ||
        !ReadVector(t, "d_soft_l2", &st.d_soft_l2, error) ||
        !ReadVector(t, "d_soft_l1", &st.d_soft_l1, error)) {
      return false;
    }
    if (st.nx() != nx || st.Q.cols() != nx || st.nu() != nu || st.R.cols() != nu || st.ng() != ng) {
      if (error != nullptr) {
        *error = "line " + std::to_string(line) + ": stage " + std::to_string(k) +
                 ": Q, R or C does not match the announced sizes nx " + std::to_string(nx) +
                 ", nu " + std::to_string(nu) + ", ng " + std::to_string(ng);
      }
      return false;
    }
  }
  if (!t.Expect("end", error)) return false;
  if (!t.done()) return t.Fail("unexpected text after 'end'", error);
  *qp = std::move(result);
  if (error != nullptr) error->clear();
  return true;
}

}  // namespace swarmpc
