#include "dbc_message.hpp"

#include <bitset>
#include <utility>
#include <vector>

namespace toolpose::can::dbc_detail {
namespace {

constexpr std::uint32_t kIndependentSignalsId = 0x40000000;  // VECTOR__INDEPENDENT_SIG_MSG

// m<n> without SG_MUL_VAL_: selected by the message's one top-level multiplexor on n.
void resolve_selector(Message& m, std::size_t k, MessageIssues& issues) {
  Signal& s = m.signals[k];
  if (s.mux != MuxRole::multiplexed || s.selector >= 0) return;
  int top = -1;
  int tops = 0;
  for (std::size_t j = 0; j < m.signals.size(); ++j) {
    if (m.signals[j].selects && m.signals[j].mux == MuxRole::multiplexor) {
      if (top < 0) top = static_cast<int>(j);
      ++tops;
    }
  }
  if (tops == 0) {
    issues.fail(k, "signal '" + s.name + "' of message '" + m.name +
                       "' is multiplexed but the message has no multiplexor (M)");
  }
  if (tops > 1) {
    issues.fail(k, "signal '" + s.name + "' of message '" + m.name +
                       "' is multiplexed, the message has several multiplexors, and no SG_MUL_VAL_ "
                       "says which selects it");
  }
  s.selector = top;
  s.selected_on = {{s.mux_value, s.mux_value}};
}

void check_chains(const Message& m, MessageIssues& issues) {
  for (std::size_t k = 0; k < m.signals.size(); ++k) {
    std::size_t steps = 0;
    for (int cur = m.signals[k].selector; cur >= 0;
         cur = m.signals[static_cast<std::size_t>(cur)].selector) {
      if (++steps > m.signals.size()) {
        issues.fail(k, "signal '" + m.signals[k].name + "' of message '" + m.name +
                           "': its multiplexors select each other in a cycle");
      }
    }
  }
}

void apply_long_names(Message& m) {
  auto long_name = [](const auto& attributes, std::string_view key) -> std::string {
    const auto it = attributes.find(key);
    return it == attributes.end() ? std::string() : it->second;
  };
  if (std::string n = long_name(m.attributes, "SystemMessageLongSymbol");
      !n.empty() && n != m.name) {
    m.short_name = std::exchange(m.name, std::move(n));
  }
  for (Signal& s : m.signals) {
    if (std::string n = long_name(s.attributes, "SystemSignalLongSymbol");
        !n.empty() && n != s.name) {
      s.short_name = std::exchange(s.name, std::move(n));
    }
  }
}

void check_names(const Message& m, MessageIssues& issues) {
  for (std::size_t k = 0; k < m.signals.size(); ++k) {
    for (std::size_t j = 0; j < k; ++j) {
      if (m.signals[j].name == m.signals[k].name) {
        issues.fail(k,
                    "message '" + m.name + "' has two signals named '" + m.signals[k].name + "'");
      }
    }
  }
}

// False when some multiplexor on both chains selects the two on disjoint values.
bool may_coexist(const Message& m, std::size_t a, std::size_t b) {
  for (const Signal* x = &m.signals[a]; x->selector >= 0;
       x = &m.signals[static_cast<std::size_t>(x->selector)]) {
    for (const Signal* y = &m.signals[b]; y->selector >= 0;
         y = &m.signals[static_cast<std::size_t>(y->selector)]) {
      if (x->selector != y->selector) continue;
      bool overlap = false;
      for (const MuxRange& r : x->selected_on) {
        for (const MuxRange& q : y->selected_on)
          overlap = overlap || (r.low <= q.high && q.low <= r.high);
      }
      if (!overlap) return false;
    }
  }
  return true;
}

// Signals that can be in one frame at once and share bits, or that reach past the message.
void check_layout(const Message& m, MessageIssues& issues) {
  if (m.id == kIndependentSignalsId) return;  // on no bus: no layout
  std::vector<std::bitset<512>> bits(m.signals.size());
  for (std::size_t k = 0; k < m.signals.size(); ++k) {
    const Signal& s = m.signals[k];
    for_each_bit(s, [&](int b) { bits[k].set(static_cast<std::size_t>(b)); });
    if (s.required_bytes > m.size) {
      issues.warn(k, "signal '" + s.name + "' reaches byte " +
                         std::to_string(s.required_bytes - 1) + " of message '" + m.name +
                         "', which is " + std::to_string(m.size) + " bytes long");
    }
    for (std::size_t j = 0; j < k; ++j) {
      if ((bits[j] & bits[k]).any() && may_coexist(m, j, k)) {
        issues.warn(k, "signals '" + m.signals[j].name + "' and '" + s.name + "' of message '" +
                           m.name + "' share bits");
      }
    }
  }
}

}  // namespace

void resolve_message(Message& m, MessageIssues& issues) {
  for (std::size_t k = 0; k < m.signals.size(); ++k) resolve_selector(m, k, issues);
  check_chains(m, issues);
  apply_long_names(m);
  check_names(m, issues);
  check_layout(m, issues);
}

}  // namespace toolpose::can::dbc_detail
