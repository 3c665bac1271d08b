// RenderSvg against Render: the same grid, one <rect> per cell in row order,
// each cell's kind the character the ASCII picture draws there.
#include "common/domain/render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <regex>
#include <string>
#include <vector>

#include "common/domain/scenario.h"

namespace scoe {
namespace {

struct Cell {
  std::string kind;
  int x, y;
};

std::vector<Cell> Cells(const std::string& svg) {
  const std::regex re(
      "<rect class=\"cell ([a-z]+)\" data-x=\"([0-9]+)\" data-y=\"([0-9]+)\"");
  std::vector<Cell> out;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re);
       it != std::sregex_iterator(); ++it) {
    out.push_back({(*it)[1], std::stoi((*it)[2]), std::stoi((*it)[3])});
  }
  return out;
}

// The grid characters of Render's picture, row by row.
std::string AsciiGrid(const std::string& text, int rows, int cols) {
  std::string out;
  size_t pos = text.find(" x\n") + 3;
  for (int x = 0; x < rows; ++x) {
    const size_t end = text.find('\n', pos);
    const std::string line = text.substr(pos, end - pos);
    for (int y = 0; y < cols; ++y) out += line[5 + 2 * y];
    pos = end + 1;
  }
  return out;
}

TEST(RenderSvgTest, MatchesTheAsciiPicture) {
  const FactoryLayout& l = DefaultLayout();
  const Factory f(l, *ParseScenario(l, "2,6;4,4;5,1;6,6"));
  const std::string svg = RenderSvg(f, f.Initial());
  EXPECT_NE(svg.find("data-rows=\"7\" data-cols=\"8\""), std::string::npos);
  const std::vector<Cell> cells = Cells(svg);
  ASSERT_EQ(cells.size(), static_cast<size_t>(l.rows * l.cols));
  const std::string ascii = AsciiGrid(Render(f, f.Initial()), l.rows, l.cols);
  int obstacles = 0, workstations = 0;
  for (size_t i = 0; i < cells.size(); ++i) {
    EXPECT_EQ(cells[i].x, static_cast<int>(i) / l.cols);
    EXPECT_EQ(cells[i].y, static_cast<int>(i) % l.cols);
    const char ch = ascii[i];
    const std::string want = ch == '#'   ? "obstacle"
                             : ch == '@' ? "agent"
                             : ch == '.' ? "free"
                                         : "ws";
    EXPECT_EQ(cells[i].kind, want) << "cell " << i << " '" << ch << "'";
    obstacles += cells[i].kind == "obstacle";
    workstations += cells[i].kind == "ws";
  }
  EXPECT_EQ(obstacles, 4);
  EXPECT_EQ(workstations, l.num_workstations);
  // One label per workstation, one agent mark, at the start (1, 1).
  EXPECT_EQ(std::count(svg.begin(), svg.end(), '\n'),
            1 + l.rows * l.cols + l.num_workstations + 1 + 1);
  EXPECT_EQ(cells[l.start].kind, "agent");
  EXPECT_NE(svg.find(">A</text>"), std::string::npos);
  // No style attributes (they would need 'unsafe-inline' under the Lab's
  // Content-Security-Policy).
  EXPECT_EQ(svg.find("style="), std::string::npos);
}

TEST(RenderSvgTest, CellSizeIsClamped) {
  const FactoryLayout& l = DefaultLayout();
  const Factory f(l, 0ULL);
  EXPECT_NE(RenderSvg(f, f.Initial(), 10).find("width=\"80\" height=\"70\""),
            std::string::npos);
  EXPECT_NE(RenderSvg(f, f.Initial(), 0).find("width=\"8\" height=\"7\""),
            std::string::npos);
  EXPECT_NE(RenderSvg(f, f.Initial(), 999).find("width=\"1600\""),
            std::string::npos);
}

}  // namespace
}  // namespace scoe
