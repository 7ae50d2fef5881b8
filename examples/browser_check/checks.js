(() => {
  const out = {};
  out.katexErrors = Array.from(document.querySelectorAll('.katex-error'))
    .map(e => e.getAttribute('title') || e.textContent).slice(0, 5);
  const skip = el => el.closest('code, pre, script, style, .katex, .katex-display, noscript, #searchresults-outer, #mdbook-help-container');
  const walker = document.createTreeWalker(document.querySelector('main') || document.body, NodeFilter.SHOW_TEXT);
  const tex = /\$[^$\s][^$]*\$|\\\(|\\\[|\\(frac|mathbb|mathcal|sum|alpha|gamma|varepsilon|theta|lambda|max|arg|left|right|text)\b/;
  out.rawTex = [];
  out.rawTags = [];
  for (let n = walker.nextNode(); n; n = walker.nextNode()) {
    if (!n.parentElement || skip(n.parentElement)) continue;
    const t = n.textContent;
    if (tex.test(t)) out.rawTex.push(t.trim().slice(0, 120));
    if (t.includes('{{#')) out.rawTags.push(t.trim().slice(0, 120));
  }
  out.brokenImages = Array.from(document.images)
    .filter(i => !i.complete || i.naturalWidth === 0).map(i => i.getAttribute('src'));
  const doc = document.documentElement;
  out.overflow = Math.max(doc.scrollWidth, document.body.scrollWidth) - doc.clientWidth;
  out.figures = document.querySelectorAll('figure.rlbook-figure').length;
  const figureImages = Array.from(document.querySelectorAll('figure.rlbook-figure img'));
  // An alt text of the number alone says nothing to a reader who cannot see the image.
  out.figuresWithoutAlt = figureImages
    .filter(i => !/^Figure \S+: \S/.test(i.getAttribute('alt') || ''))
    .map(i => i.getAttribute('src'));
  // The alt text says what the caption says: after its number, it begins with the caption's
  // first words (up to three, before any math, code or punctuation, which the alt text spells
  // in plain characters).
  const plain = t => t.replace(/[\u2018\u2019]/g, "'").replace(/\s+/g, ' ').trim().toLowerCase();
  out.altNotFromCaption = figureImages.filter(i => {
    const alt = /^Figure (\S+): (.*)$/s.exec(i.getAttribute('alt') || '');
    const caption = i.closest('figure').querySelector('figcaption');
    if (!alt || !caption) return true;
    const lead = plain(alt[2]).match(/^[\p{L}\p{N}' -]+/u);
    const words = lead ? lead[0].trim().split(' ').slice(0, 3).join(' ') : '';
    return words === '' || !plain(caption.innerText).startsWith(plain(`Figure ${alt[1]}. ${words}`));
  }).map(i => i.getAttribute('src'));
  // At a phone's width a figure's text is too small to read: each must open at full size.
  out.figuresWithoutFullSize = figureImages
    .filter(i => { const a = i.closest('a'); return !a || a.getAttribute('href') !== i.getAttribute('src'); })
    .map(i => i.getAttribute('src'));
  // What a reader of a narrow screen needs from wide content: a table or display equation
  // wider than the text column scrolls inside its own box (never past the column), and shows
  // that it does (the stylesheet's edge shadows are background gradients); a figure never
  // runs past its own box.
  const main = document.querySelector('main') || document.body;
  const column = main.getBoundingClientRect();
  out.wideWithoutScroll = [];
  out.scrollWithoutCue = [];
  for (const box of main.querySelectorAll('table, .katex-display')) {
    const name = (box.tagName === 'TABLE' ? 'table ' : 'equation ') +
      (box.textContent || '').trim().replace(/\s+/g, ' ').slice(0, 40);
    const r = box.getBoundingClientRect();
    const css = getComputedStyle(box);
    if (r.left < column.left - 1 || r.right > column.right + 1) {
      out.wideWithoutScroll.push(name);
    } else if (box.scrollWidth > box.clientWidth + 1) {
      if (css.overflowX !== 'auto' && css.overflowX !== 'scroll') out.wideWithoutScroll.push(name);
      else if (!css.backgroundImage.includes('gradient')) out.scrollWithoutCue.push(name);
    }
  }
  out.figuresTooWide = figureImages
    .filter(i => i.getBoundingClientRect().width > i.closest('figure').clientWidth + 1)
    .map(i => i.getAttribute('src'));
  // 13.10.1's method table turns into one card per method below 760 px: nothing to scroll.
  out.methodsScroll = window.innerWidth < 760 &&
    Array.from(main.querySelectorAll('.rlbook-methods table'))
      .some(t => t.scrollWidth > t.clientWidth + 1);
  // A figure's or table's "Data:" and "Code:" links open the file's page of the book; a raw
  // CSV would download and a raw .rs show as unhighlighted text.
  out.rawLinks = Array.from(main.querySelectorAll('.rlbook-sources a[href], figure a[href]'))
    .map(a => a.getAttribute('href'))
    .filter(h => /\.(csv|rs)$/.test(h.split('#')[0]));
  // Every link of the text that stays in the book, as the browser resolves it: the check
  // opens each target's file (and finds its anchor) outside the page.
  out.links = Array.from(new Set(Array.from(main.querySelectorAll('a[href]'))
    .map(a => a.href).filter(h => h.startsWith('file:'))));
  // The sidebar folds the generated pages (data files, source files) under their group: a
  // group's entries show only on the group's own page and on its members' pages. mdBook also
  // lists the open page's headings in the sidebar; those are `#` links of this page and are
  // no group's entries.
  const sidebar = document.querySelector('mdbook-sidebar-scrollbox');
  const entries = sidebar
    ? Array.from(sidebar.querySelectorAll('a[href]')).filter(a => !a.getAttribute('href').startsWith('#'))
    : [];
  const visible = a => a.getClientRects().length > 0;
  const here = entries.find(a => a.classList.contains('active'));
  const openGroups = new Set();
  if (here) {
    const item = here.closest('li');
    openGroups.add(here.closest('ol.section'));
    if (item) openGroups.add(item.querySelector(':scope > ol.section'));
  }
  out.sidebarLinks = entries.filter(visible).length;
  out.sidebarUnfolded = entries
    .filter(a => visible(a) && a.closest('ol.section') && !openGroups.has(a.closest('ol.section')))
    .map(a => a.getAttribute('href'));
  out.formulas = document.querySelectorAll('.katex').length;
  return JSON.stringify(out);
})()
