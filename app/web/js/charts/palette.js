// One colour per design wherever designs are set side by side (the design page's pair, the
// compare page's up to eight): the first two are the design page's blue and red.
export const DESIGN_COLORS = ["#1f5fbf", "#d7263d", "#1b7f3b", "#c05600", "#7b3fb5", "#00838f", "#b8860b", "#4d4d4d"];

export const designColor = (n) => DESIGN_COLORS[n % DESIGN_COLORS.length];
