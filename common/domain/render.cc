#include "common/domain/render.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace scoe {
namespace {

std::string Remaining(const FactoryLayout& l, int item, int progress) {
  std::string out;
  for (int k = progress; k < l.item_length[item]; ++k) {
    if (!out.empty()) out += ',';
    out += static_cast<char>('A' + l.item_sequence[item][k]);
  }
  return out.empty() ? "done" : out;
}

}  // namespace

std::string Render(const Factory& factory, const FactoryState& s) {
  const FactoryLayout& l = factory.layout();
  std::string out = "   y";
  for (int y = 0; y < l.cols; ++y) absl::StrAppend(&out, " ", y % 10);
  out += "\n x\n";
  for (int x = 0; x < l.rows; ++x) {
    absl::StrAppend(&out, absl::StrFormat("%2d  ", x));
    for (int y = 0; y < l.cols; ++y) {
      const int c = l.CellIndex(x, y);
      char ch = '.';
      if (l.ws_at[c] >= 0) {
        ch = static_cast<char>('A' + l.ws_type[l.ws_at[c]]);
      } else if ((factory.obstacles() >> c) & 1) {
        ch = '#';
      } else if (c == s.agent) {
        ch = '@';
      }
      absl::StrAppend(&out, " ", std::string(1, ch));
    }
    out += "\n";
  }
  for (int w = 0; w < l.num_workstations; ++w) {
    absl::StrAppend(
        &out, absl::StrFormat("W%d %c (%d, %d):", w, 'A' + l.ws_type[w],
                              l.CellX(l.ws_cell[w]), l.CellY(l.ws_cell[w])));
    for (int i = 0; i < l.num_items; ++i) {
      const int p = FactoryState::Progress(s.items[i]);
      if (FactoryState::Location(s.items[i]) == w && i != s.carried) {
        absl::StrAppend(&out, " I", i, "[", Remaining(l, i, p), "]");
      }
    }
    out += "\n";
  }
  absl::StrAppend(&out, "agent (", l.CellX(s.agent), ", ", l.CellY(s.agent),
                  ") carrying ");
  if (s.carried >= 0) {
    absl::StrAppend(
        &out, "I", s.carried, "[",
        Remaining(l, s.carried, FactoryState::Progress(s.items[s.carried])),
        "]");
  } else {
    out += "nothing";
  }
  absl::StrAppend(&out, ", step ", s.t, " of ", l.max_steps, "\n");
  return out;
}

std::string RenderSvg(const Factory& factory, const FactoryState& s,
                      int cell_px) {
  const FactoryLayout& l = factory.layout();
  const int px = cell_px < 1 ? 1 : (cell_px > 200 ? 200 : cell_px);
  const int w = l.cols * px, h = l.rows * px;
  std::string out = absl::StrFormat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"scoe-grid\" "
      "width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\" data-rows=\"%d\" "
      "data-cols=\"%d\">\n",
      w, h, w, h, l.rows, l.cols);
  std::string marks;
  for (int x = 0; x < l.rows; ++x) {
    for (int y = 0; y < l.cols; ++y) {
      const int c = l.CellIndex(x, y);
      const char* kind = "free";
      const char* fill = "#ffffff";
      if (l.ws_at[c] >= 0) {
        kind = "ws";
        fill = "#cfe0f5";
        absl::StrAppendFormat(
            &marks,
            "<text class=\"ws-label\" x=\"%d\" y=\"%d\" "
            "text-anchor=\"middle\" dominant-baseline=\"central\" "
            "font-family=\"sans-serif\" font-size=\"%d\" "
            "fill=\"#17365d\">%c</text>\n",
            y * px + px / 2, x * px + px / 2, px * 2 / 3,
            'A' + l.ws_type[l.ws_at[c]]);
      } else if ((factory.obstacles() >> c) & 1) {
        kind = "obstacle";
        fill = "#3a3a3a";
      } else if (c == s.agent) {
        kind = "agent";
        absl::StrAppendFormat(&marks,
                              "<circle class=\"agent-mark\" cx=\"%d\" "
                              "cy=\"%d\" r=\"%d\" fill=\"#d9480f\"/>\n",
                              y * px + px / 2, x * px + px / 2, px / 3);
      }
      absl::StrAppendFormat(
          &out,
          "<rect class=\"cell %s\" data-x=\"%d\" data-y=\"%d\" x=\"%d\" "
          "y=\"%d\" width=\"%d\" height=\"%d\" fill=\"%s\" "
          "stroke=\"#9a9a9a\" stroke-width=\"1\"/>\n",
          kind, x, y, y * px, x * px, px, px, fill);
    }
  }
  absl::StrAppend(&out, marks, "</svg>\n");
  return out;
}

}  // namespace scoe
